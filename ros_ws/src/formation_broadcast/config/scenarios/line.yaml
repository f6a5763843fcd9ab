# Straight-line leader at 0.3 m/s, two followers in the default triangle, noise on.
scenario: line
duration_s: 30.0
rate_hz: 50.0
steady_from_s: 10.0
trajectory:
  type: line
  start: [-3.0, -1.0]
  direction: 0.3             # rad
  speed: 0.3                 # m/s
  heading: 0.3
formation:
  shape: triangle
  frame: leader
initial_poses:
  leader: [-3.0, -1.3, 0.0]
noise_enabled: true
