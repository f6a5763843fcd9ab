"""Simulated four-wheel Swedish omni robot: pure cores and the robot node."""
