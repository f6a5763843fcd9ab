# Figure-eight leader, three followers in single file (leader frame), no noise.
scenario: figure_eight
duration_s: 40.0
rate_hz: 50.0
steady_from_s: 10.0
trajectory:
  type: figure_eight
  amplitude_x: 2.0           # m
  amplitude_y: 2.0           # m
  omega: 0.2                 # rad/s
  heading: 0.0
formation:
  shape: line
  followers: 3
  spacing: 0.9               # m between robots
  frame: world               # world-frame offsets: the file stays behind in x
initial_poses:
  leader: [-0.3, 0.2, 0.0]
noise_enabled: false
