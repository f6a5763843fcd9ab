# Self-evolving, shown (issue 12): the circle, and at trajectory time 20 s every robot's wheel
# radius drops by 20 % (wear); the tuner must re-identify the plant and recover.
scenario: circle_wear
duration_s: 40.0
rate_hz: 50.0
steady_from_s: 10.0          # RMS and max errors are taken over t >= this
leader_timeout: 0.35          # s; plus a follower tick, a robot tick and the brake (0.08-0.1 s): stopped within 0.5 s
trajectory:
  type: circle
  radius: 1.75               # m
  omega: 0.35                # rad/s
  heading: 0.7853981633974483  # pi/4 rad
  center: [0.0, 0.0]
formation:
  shape: triangle            # isosceles: 1.0 m behind the leader, 0.6 m to each side
  frame: leader              # offsets rotate with the leader's heading
  spacing: 1.0
initial_poses:               # start off the trajectory, as in the paper's Fig. 9
  leader: [1.25, -0.5, 0.0]
  follower_1: [0.3, 0.2, 0.0]
  follower_2: [1.0, -1.6, 0.0]
noise_enabled: false
noise:                       # used with --noise on
  sensor_sigma_xy: 0.01      # m
  sensor_sigma_theta: 0.01   # rad
  wheel_speed_noise_std: 0.2 # rad/s on each wheel
handover:                    # when the leader is silent this long, the first fresh successor leads
  successors: [follower_1, follower_2]
  timeout_s: 1.0             # s, > leader_timeout: the followers hold first, then re-form
  leader_return: resume      # the returning leader leads again (or: stay)
plant_changes:               # at trajectory time time_s, set a plant field of the robots (default: all)
  - time_s: 20.0
    field: plant_wheel_radius_scale   # true wheel radius / nominal
    value: 0.8
