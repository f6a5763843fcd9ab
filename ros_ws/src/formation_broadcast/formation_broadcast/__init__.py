"""Leader trajectories, broadcast leader-follower formation, run tooling."""
