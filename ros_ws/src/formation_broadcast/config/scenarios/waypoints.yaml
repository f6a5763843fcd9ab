# A square of waypoints with minimum-jerk timing, four followers in a wedge.
scenario: waypoints
duration_s: 60.0
rate_hz: 50.0
steady_from_s: 10.0
trajectory:
  type: waypoints
  points: [[0, 0, 0], [3, 0, 0], [3, 3, 1.5707963267948966], [0, 3, 3.141592653589793], [0, 0, 0]]
  speed: 0.4                 # peak m/s on a segment
  turn_rate: 0.5             # peak rad/s on a segment
formation:
  shape: wedge
  followers: 4
  spacing: 0.8
  frame: leader
initial_poses:
  leader: [0.0, 0.0, 0.0]
noise_enabled: false
