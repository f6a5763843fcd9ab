# The paper's second experiment (§4, Fig. 13-16): leader on the 3-petal daisy, with noise.
scenario: daisy
duration_s: 40.0
rate_hz: 50.0
steady_from_s: 10.0          # RMS and max errors are taken over t >= this
leader_timeout: 0.35          # s; plus a follower tick, a robot tick and the brake (0.08-0.1 s): stopped within 0.5 s
trajectory:
  type: daisy
  a: 0.6                   # m
  r_prime: 0.42             # m
  petals: 3
  b: 1.0                    # lost in the paper text: DESIGN.md
  omega: 0.35                # rad/s
  heading: 0.7853981633974483  # pi/4 rad
  center: [0.0, 0.0]
formation:
  shape: triangle            # isosceles: 1.0 m behind the leader, 0.6 m to each side
  frame: leader              # offsets rotate with the leader's heading
  spacing: 1.0
initial_poses:               # start off the trajectory, as in the paper's Fig. 9
  leader: [0.7, -0.4, 0.0]
  follower_1: [-0.6, 0.4, 0.0]
  follower_2: [0.3, -1.4, 0.0]
noise_enabled: true
noise:                       # used with --noise on
  sensor_sigma_xy: 0.01      # m
  sensor_sigma_theta: 0.01   # rad
  wheel_speed_noise_std: 0.2 # rad/s on each wheel
handover:                    # when the leader is silent this long, the first fresh successor leads
  successors: [follower_1, follower_2]
  timeout_s: 1.0             # s, > leader_timeout: the followers hold first, then re-form
  leader_return: resume      # the returning leader leads again (or: stay)
