"""ROS 2 node of one simulated omni robot (thin wrapper around :class:`RobotCore`).

``ros2 run omni_robot robot --ros-args -p name:=leader``

Subscribes ``/<name>/reference`` (nav_msgs/Odometry: desired pose + feedforward
world velocity) and ``/<name>/gains`` (std_msgs/Float64MultiArray, 9 gains, 12 with
the tuner's identified plant gain, 15 with its feedforward lead on the reference
acceleration, the difference of the last two references' velocities; without a lead on the
topic the feedforward leads by half a period, the delay of the command's zero-order hold).
Publishes ``/formation/odom`` (its Kalman estimate and covariance; the
``broadcast_topic`` parameter moves it for a fault relay),
``/<name>/cmd``, ``/<name>/wheel_speeds`` (while subscribed) and ``/<name>/ground_truth``.
The latched ``/formation/trajectory_clock`` times the plant changes and restarts the noise
from ``seed`` at the trajectory's t = 0 (:class:`~omni_robot.robot_core.NoiseRestart`).
Each tick moves the plant over the period since the last one with the command of what had
arrived by that last tick (the reference moved to it, the gains of then): a command acts only
after it is computed, as on a real robot and behind an external base.

With ``base:=external`` it simulates nothing: each ``/<name>/odom`` message (a base's
odometry or localisation, ``nav_msgs/Odometry`` in ``odom_frame``, whose origin is
``initial_pose``) is fused in the pose filter and answered at once with the eq. 17 command as
a body-frame ``geometry_msgs/TwistStamped`` on ``/<name>/cmd_vel`` (``base_frame``, rotated by
the estimated heading). The broadcast and ``/<name>/cmd`` keep their meaning: the estimate at
the odom's stamp with the command that brought the robot there. The base (``base_sim`` or a
real one) publishes the ground truth and wheel speeds.
"""

from collections import Counter
import math
import sys

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.time import Time
from rcl_interfaces.msg import SetParametersResult
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header

from omni_robot.controller import acceleration_between_references, validate_gains
from omni_robot.diagnostics import OK, WARN, DiagnosticsReporter, Health, rejected_values
from omni_robot.kinematics import OmniGeometry
from omni_robot.kinematics import compose_pose, world_to_body, wrap_angle
from omni_robot.log_throttle import WarningThrottle
from omni_robot.messages import (MessageRejected, clock_origin_ns, float64_array_from_cdr,
                                 gains_from_message,
                                 odometry_from_cdr, odometry_to_cdr,
                                 pose_velocity_from_odometry, raw_callback, stamp_from_ns,
                                 stamp_to_seconds, twist_stamped_to_cdr, wheel_state_to_cdr)
from omni_robot.naming import robot_names
from omni_robot.node_runner import run_node
from omni_robot.plant import PLANT_CHANGE_FIELDS, PlantConfig, changed_plant
from omni_robot.plausibility import GATE_PARAMETERS, PlausibilityGate, \
    gate_settings_from_parameters
from omni_robot.robot_core import (DEFAULT_KD, DEFAULT_KI, DEFAULT_KP, ExternalBaseCore,
                                   NoiseRestart, RobotConfig, RobotCore)
from omni_robot.ros_params import ParamSpec, declare_all
from omni_robot.sensor import PoseSensor
from omni_robot.sharing import in_process
from omni_robot.sim_time import read_clock_ns
from omni_robot.tick_group import periodic_tick, run_alone

BROADCAST_TOPIC = 'formation/odom'


def broadcast_qos(robot_count):
    """The sensor-data profile with a queue of two broadcasts per robot of the formation.

    Every robot publishes on the one broadcast topic, so a keep-last queue of 5 (the
    sensor-data depth) holds 100/N ms of a formation of N robots at 50 Hz: two periods of every
    robot lets a subscriber stall 40 ms without losing a broadcast.
    """
    return QoSProfile(history=qos_profile_sensor_data.history,
                      depth=max(qos_profile_sensor_data.depth, 2 * int(robot_count)),
                      reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability)
#: formation_broadcast's latched trajectory clock (that package depends on this one).
TRAJECTORY_CLOCK_TOPIC = 'formation/trajectory_clock'
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Where the plant is: simulated in this node, or a base behind cmd_vel/odom.
BASES = ('sim', 'external')
#: Longest step the simulation integrates at once (s); a longer gap is counted and clipped.
MAX_STEP_S = 0.25

#: The simulated plant and sensor (the robot node's with ``base: sim``, and ``base_sim``'s).
PLANT_PARAMETERS = [
    ParamSpec('plant_wheel_radius_scale', 1.0, 'True wheel radius / nominal (plant mismatch)',
              (0.1, 10.0), read_only=True),
    ParamSpec('max_wheel_speed', 30.0, 'Wheel angular speed limit (rad/s)', (0.1, 1000.0),
              read_only=True),
    ParamSpec('motor_time_constant', 0.0, 'First-order motor lag (s), 0 = none', (0.0, 10.0),
              read_only=True),
    ParamSpec('slip', 0.0, 'Fraction of rim speed lost to slip', (0.0, 0.99), read_only=True),
    ParamSpec('wheel_speed_noise_std', 0.0, 'Process noise on applied wheel speeds (rad/s)',
              (0.0, 100.0), read_only=True),
    ParamSpec('sensor_sigma_xy', 0.0, 'Pose measurement noise std, position (m)', (0.0, 10.0),
              read_only=True),
    ParamSpec('sensor_sigma_theta', 0.0, 'Pose measurement noise std, heading (rad)',
              (0.0, 10.0), read_only=True),
    ParamSpec('seed', 0, 'Seed of the noise generator', (0, 2**31 - 1), read_only=True),
]

PARAMETERS = [
    ParamSpec('name', '', "Robot name: child_frame_id and its topics' prefix ('': the last "
              'segment of the namespace, if any, else the node name; see omni_robot.naming)',
              read_only=True),
    ParamSpec('initial_pose', [0.0, 0.0, 0.0], 'True start pose [x m, y m, theta rad] (with '
              'base external: the world pose of the odom frame)', read_only=True),
    ParamSpec('base', 'sim', "'sim': this node simulates the plant and sensor; 'external': "
              'it drives a base by /<name>/cmd_vel and fuses /<name>/odom', read_only=True),
    ParamSpec('odom_frame', '', "frame_id of the base's odom ('': <name>/odom)",
              read_only=True),
    ParamSpec('base_frame', '', "The base's body frame: odom's child_frame_id and cmd_vel's "
              "frame_id ('': <name>/base_link)", read_only=True),
    ParamSpec('rate_hz', 50.0, 'Control and publish rate', (1.0, 1000.0), read_only=True),
    ParamSpec('tick_last', False, "In a container, tick after the batch of the container's "
              'robots, with a clock reading and a step of its own: for the robot every '
              'follower waits for, whose broadcast then carries the latest state',
              read_only=True),
    ParamSpec('wheel_radius', 0.0508, 'Nominal wheel radius r (m)', (1e-3, 1.0), read_only=True),
    ParamSpec('half_length', 0.25, 'Wheel-to-centre distance L (m)', (1e-3, 10.0),
              read_only=True),
    *PLANT_PARAMETERS,
    ParamSpec('kf_process_noise', [1e-3, 1e-3, 1e-3], 'KF Q diagonal (m^2/s, m^2/s, rad^2/s)',
              read_only=True),
    ParamSpec('kf_measurement_variance', [1e-4, 1e-4, 1e-4], 'KF R diagonal (m^2, m^2, rad^2)',
              read_only=True),
    ParamSpec('control_on', 'estimate', "Feedback: 'estimate' (KF) or 'measurement' (raw)",
              read_only=True),
    ParamSpec('kp', list(DEFAULT_KP), 'Initial K_P diagonal (x, y, theta); after the start '
              'the gains come from /<name>/gains only (the current ones are on /diagnostics)',
              read_only=True),
    ParamSpec('ki', list(DEFAULT_KI), 'Initial K_I diagonal (x, y, theta); see kp',
              read_only=True),
    ParamSpec('kd', list(DEFAULT_KD), 'Initial K_D diagonal (x, y, theta); see kp',
              read_only=True),
    ParamSpec('max_gain', 50.0, 'Largest gain accepted (parameters and /<name>/gains)',
              (0.0, 1e6), read_only=True),
    ParamSpec('max_kd', 0.9, 'Largest K_D accepted (parameters and /<name>/gains; discrete '
              'stability needs kd < 1)', (0.0, 10.0), read_only=True),
    ParamSpec('reference_timeout', 0.5, 'Hold still when the reference is older than this (s)',
              (0.01, 60.0)),
    ParamSpec('position_limit', 100.0, 'Largest |x|, |y| accepted in a reference (m)',
              (0.0, 1e6)),
    ParamSpec('speed_limit', 5.0, 'Largest reference speed accepted, and how fast the '
              "plausibility gate lets a reference move (m/s)", (1e-3, 1e3), read_only=True),
    ParamSpec('rate_limit', 10.0, 'Largest reference turn rate accepted, and how fast the '
              'plausibility gate lets a reference turn (rad/s)', (1e-3, 1e3), read_only=True),
    ParamSpec('broadcast_topic', BROADCAST_TOPIC, 'Where the estimate is broadcast (a fault '
              'relay in between publishes it on /formation/odom)', read_only=True),
    ParamSpec('plant_change_times', [0.0], 'Trajectory times (s) of scheduled plant changes '
              '(empty: none; the first entry 0 with no field is the empty default)',
              read_only=True),
    ParamSpec('plant_change_fields', [''], 'Plant field each change sets: '
              + ', '.join(PLANT_CHANGE_FIELDS), read_only=True),
    ParamSpec('plant_change_values', [0.0], 'Value each change sets', read_only=True),
    ParamSpec('trajectory_clock_topic', TRAJECTORY_CLOCK_TOPIC, 'Latched clock time of the '
              "trajectory's t = 0 (plant changes are timed from it)", read_only=True),
    # The reference's speed and turn limits are speed_limit and rate_limit above.
    *[spec for spec in GATE_PARAMETERS
      if spec.name not in ('gate_speed_limit', 'gate_rate_limit')],
]


def plant_changes_from_parameters(values):
    """Scheduled ``(time_s, field, value)`` changes, sorted by time; validated.

    Raises
    ------
    ValueError
        Naming the parameter: lists of different lengths, a negative or non-finite time,
        or an unknown field.
    """
    times, fields = values['plant_change_times'], values['plant_change_fields']
    changes_values = values['plant_change_values']
    if list(fields) == ['']:
        return []
    if not len(times) == len(fields) == len(changes_values):
        raise ValueError('plant_change_times, plant_change_fields and plant_change_values must '
                         'have the same length')
    for time_s, field_name in zip(times, fields):
        if not (math.isfinite(time_s) and time_s >= 0.0):
            raise ValueError(f'plant_change_times must be finite and >= 0, got {time_s!r}')
        if field_name not in PLANT_CHANGE_FIELDS:
            raise ValueError(f'plant_change_fields: {field_name!r} is not one of '
                             f'{PLANT_CHANGE_FIELDS}')
    return sorted(zip(times, fields, changes_values))


def robot_config_from_parameters(values):
    """Build a :class:`RobotConfig` from the node's parameter values (validated by the cores)."""
    nominal = OmniGeometry(wheel_radius=values['wheel_radius'],
                           half_length=values['half_length'])
    true_geometry = OmniGeometry(
        wheel_radius=values['wheel_radius'] * values['plant_wheel_radius_scale'],
        half_length=values['half_length'])
    plant = PlantConfig(geometry=true_geometry, max_wheel_speed=values['max_wheel_speed'],
                        motor_time_constant=values['motor_time_constant'],
                        wheel_speed_noise_std=values['wheel_speed_noise_std'],
                        slip=values['slip'])
    kp, ki, kd = validate_gains(values['kp'], values['ki'], values['kd'], values['max_gain'],
                                values['max_kd'])
    return RobotConfig(
        nominal_geometry=nominal, plant=plant,
        sensor=PoseSensor(values['sensor_sigma_xy'], values['sensor_sigma_theta']),
        kf_process_noise_density=tuple(values['kf_process_noise']),
        kf_measurement_variance=tuple(values['kf_measurement_variance']),
        kp=tuple(kp), ki=tuple(ki), kd=tuple(kd), control_on=values['control_on'],
        # A command held over one period acts, on average, half a period after the reference
        # it was computed for (the zero-order hold): the feedforward leads by that until a
        # tuner sends its own lead.
        lead=(0.5 / values['rate_hz'],) * 3)


class RobotNode(Node):
    """One simulated robot; see the module docstring for its topics."""

    def __init__(self, node_name='robot', **kwargs):
        super().__init__(node_name, **kwargs)
        self.warnings = WarningThrottle(self.get_logger())
        self.params = declare_all(self, PARAMETERS)
        self.names = robot_names(self.params['name'], self.get_namespace(), self.get_name())
        self.robot_name = self.names.robot
        if self.params['base'] not in BASES:
            raise ValueError(f"parameter 'base' must be one of {', '.join(BASES)}, got "
                             f"{self.params['base']!r}")
        self.external = self.params['base'] == 'external'
        self.odom_frame = self.params['odom_frame'] or f'{self.robot_name}/odom'
        self.base_frame = self.params['base_frame'] or f'{self.robot_name}/base_link'
        self.config = config = robot_config_from_parameters(self.params)
        self.initial_pose = initial_pose = np.asarray(self.params['initial_pose'], dtype=float)
        # With an external base the filter starts at the base's first odom message.
        self.core = None if self.external else RobotCore(
            config, initial_pose, np.random.default_rng(self.params['seed']))
        self.last_odom_s = None
        self.controller_gains = None
        self.previous_command = (np.zeros(3), np.zeros(3))
        self.period = 1.0 / self.params['rate_hz']
        self.reference = None
        # What the next step's command may use: the reference and gains at the last tick.
        self.inputs_at_last_tick = ((None, None, None), None)
        self.applied_gains = None
        self.reference_acceleration = np.zeros(3)
        self.gate = PlausibilityGate(gate_settings_from_parameters(
            self.params, self.params['speed_limit'], self.params['rate_limit']))
        self.was_holding = True
        self.reference_was_fresh = False  # at the last _reference_for, for its log lines
        self.rejected = Counter()
        self.ticks = 0
        self.missed_ticks = 0
        self.published = 0
        self.last_tick_time = None
        self.wheel_angles = np.zeros(4)
        self.gain_updates = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)

        own, shared = self.names.own, self.names.shared
        # In a container its followers and tuner read the broadcast in process, and its
        # monitor the ground truth (issue 15).
        self.odom_pub = in_process(self, self.create_publisher(
            Odometry, shared(self.params['broadcast_topic']), qos_profile_sensor_data))
        self.cmd_pub = self.create_publisher(TwistStamped, own('cmd'), qos_profile_sensor_data)
        if self.external:
            # Reliable: matches a ros2_control base's reliable subscription and a best-effort one.
            self.cmd_vel_pub = self.create_publisher(
                TwistStamped, own('cmd_vel'),
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
            self.create_subscription(
                Odometry, own('odom'),
                raw_callback(odometry_from_cdr, self._on_odom,
                             lambda error: self._reject('odom', error)),
                qos_profile_sensor_data, raw=True)
        else:
            self.wheel_pub = self.create_publisher(JointState, own('wheel_speeds'),
                                                   qos_profile_sensor_data)
            self.truth_pub = in_process(self, self.create_publisher(
                Odometry, own('ground_truth'), qos_profile_sensor_data))
        # Taken and published as bytes, read and written without rclpy's conversions
        # (omni_robot.cdr): these are a robot's messages of every tick.
        reference = self.create_subscription(
            Odometry, own('reference'),
            raw_callback(odometry_from_cdr, self._on_reference,
                         lambda error: self._reject('reference', error)),
            qos_profile_sensor_data, raw=True)
        self.create_subscription(
            Float64MultiArray, own('gains'),
            raw_callback(float64_array_from_cdr, self._on_gains,
                         lambda error: self._reject('gains', error)),
            RELIABLE_QOS, raw=True)
        self.plant_changes = plant_changes_from_parameters(self.params)
        if self.plant_changes and self.external:
            raise ValueError('plant_change_times: an external base has no simulated plant to '
                             'change')
        self.trajectory_origin_ns = None
        self.noise_restart = NoiseRestart(self.params['seed'])
        if not self.external:  # for the plant changes and the noise restart
            self.create_subscription(Header, shared(self.params['trajectory_clock_topic']),
                                     self._on_trajectory_clock, LATCHED_QOS)
        if not self.external:
            # In a container, the timer of a group that steps its robots together.
            self.timer = periodic_tick(self, self.period, self._on_tick, self.tick_steps,
                                       last=self.params['tick_last'])
        self.diagnostics = DiagnosticsReporter(self, 'robot', self.robot_name, self.health)
        driver = (f'driving the base on {self.cmd_vel_pub.topic_name} at each odom message'
                  if self.external else f'running at {self.params["rate_hz"]:g} Hz')
        self.get_logger().info(
            f'robot {self.robot_name!r} at {initial_pose.tolist()} {driver}; holding until a '
            f'reference arrives on {reference.topic_name}')

    def _reject(self, topic, error):
        self.rejected[error.reason] += 1
        self.warnings.warning(
            'rejected', 2.0, f'rejected {topic} message ({error}); '
            f'{sum(self.rejected.values())} rejected so far, last good value kept')

    def _on_reference(self, msg):
        if msg.child_frame_id != self.robot_name:
            self._reject('reference', MessageRejected(
                'unknown_robot', f'child_frame_id {msg.child_frame_id!r} is not '
                f'{self.robot_name!r}'))
            return
        try:
            pose, velocity = pose_velocity_from_odometry(
                msg, self.params['position_limit'], self.params['speed_limit'],
                self.params['rate_limit'])
        except MessageRejected as error:
            self._reject('reference', error)
            return
        stamp_s = stamp_to_seconds(msg.header.stamp)
        verdict = self.gate.check(self.robot_name, stamp_s, pose, velocity,
                                  read_clock_ns(self.get_clock()) * 1e-9)
        if not verdict.accepted:
            self.warnings.warning(
                'gated', 2.0, f'gated reference ({verdict.reason}); '
                f'{sum(self.gate.rejected.values())} gated so far, last good value kept')
            return
        if verdict.acquired:
            self.get_logger().info(f'reference acquired at {np.round(pose, 3).tolist()} after '
                                   f'{self.gate.settings.reacquire_count} consistent messages')
        previous, self.reference = self.reference, (pose, velocity, stamp_s)
        self.reference_acceleration = acceleration_between_references(
            None if previous is None else previous[1:], (velocity, stamp_s),
            self.params['reference_timeout'])

    def _on_trajectory_clock(self, msg):
        origin_ns = clock_origin_ns(msg)
        if origin_ns is None:
            self.rejected['bad_clock'] += 1
            return
        self.trajectory_origin_ns = origin_ns
        self.noise_restart.set_origin(origin_ns)

    def _restart_noise_if_due(self, now):
        rng = self.noise_restart.due(now.nanoseconds)
        if rng is not None:
            self.core.restart_noise(rng)
            self.get_logger().info(f'noise restarted from seed {self.params["seed"]} at the '
                                   "trajectory's t = 0")

    def _apply_due_plant_changes(self, now):
        """Apply every scheduled plant change whose trajectory time has come (once each)."""
        if self.trajectory_origin_ns is None:
            return
        elapsed = (now.nanoseconds - self.trajectory_origin_ns) * 1e-9
        while self.plant_changes and self.plant_changes[0][0] <= elapsed:
            time_s, field_name, value = self.plant_changes.pop(0)
            plant = self.core.plant
            plant.config = changed_plant(plant.config, field_name, value,
                                         self.core.config.nominal_geometry.wheel_radius)
            self.get_logger().info(f'plant change at trajectory time {elapsed:.2f} s '
                                   f'(scheduled {time_s:g} s): {field_name} = {value:g}')

    def _on_gains(self, msg):
        try:
            gains = gains_from_message(msg, self.params['max_gain'], self.params['max_kd'],
                                       default_lead=self.config.lead)
        except MessageRejected as error:
            self._reject('gains', error)
            return
        self.controller_gains = gains
        if self.external:  # its next command comes after this; a simulated one's at a tick
            self._apply_gains(gains)
        self.gain_updates += 1

    def _apply_gains(self, gains):
        """Give the controller ``gains`` (accepted ones, or None: keep the current) unless it
        has them; an external base's are kept until its filter starts."""
        if self.core is not None and gains is not None and gains is not self.applied_gains:
            kp, ki, kd, plant_gain, lead = gains
            self.core.controller.set_gains(kp, ki, kd)
            self.core.controller.set_plant_gain(plant_gain)
            self.core.controller.set_lead(lead)
            self.applied_gains = gains

    def _on_set_parameters(self, parameters):
        updates = {p.name: p.value for p in parameters}
        self.params.update(updates)
        return SetParametersResult(successful=True)

    def reference_age(self, now):
        """Age (s) of the accepted reference by its stamp, or None before the first."""
        return None if self.reference is None else now.nanoseconds * 1e-9 - self.reference[2]

    def reference_is_fresh(self, now):
        """Whether the accepted reference is at most ``reference_timeout`` old by its stamp
        (and not stamped ahead of ``now`` beyond the gate's future tolerance)."""
        age = self.reference_age(now)
        return age is not None and \
            -self.gate.settings.future_tolerance_s <= age <= self.params['reference_timeout']

    def current_reference(self, now):
        """The latest reference moved to ``now`` along its velocity and the acceleration of
        the last two references.

        The reference is stamped when it was computed; moving it by its age (clipped to
        ``[-reference_timeout, reference_timeout]``) removes the up-to-one-period offset
        between the reference's tick and this robot's tick, backwards too (a reference
        stamped after ``now``). The velocity moves by the acceleration over at most one
        period (``phase``): the stamp's velocity would act up to a tick early or late, by
        the phase of two timers, which the controller's lead (identified offline, where
        there is no such phase) cannot know; a reference older than a tick (lost messages)
        accelerates no further. The pose moves along that velocity, i.e. by
        ``v age + a phase (age - phase / 2)``, which is ``v age + a age^2 / 2`` within a
        period: without the second term a turning reference is off by up to
        ``a T^2 / 2`` by the timers' phase (43 um on the paper's circle at 50 Hz).
        """
        pose, velocity, stamp = self.reference
        limit = self.params['reference_timeout']
        age = min(max(now.nanoseconds * 1e-9 - stamp, -limit), limit)
        phase = min(max(age, -self.period), self.period)
        # Floats, not three-element arrays (every robot's every tick): the same operations as
        # predict_pose(pose, mean_velocity, age) and velocity + phase * acceleration.
        (x, y, heading), (vx, vy, rate) = pose.tolist(), velocity.tolist()
        ax, ay, angular = self.reference_acceleration.tolist()
        # The mean velocity over the age: v + a phase (1 - phase / (2 age)).
        if age == 0.0:
            mean_x, mean_y, mean_rate = vx, vy, rate
        else:
            mean = phase - 0.5 * phase * phase / age
            mean_x, mean_y, mean_rate = vx + mean * ax, vy + mean * ay, rate + mean * angular
        return (np.array([x + age * mean_x, y + age * mean_y,
                          wrap_angle(heading + age * mean_rate)]),
                np.array([vx + phase * ax, vy + phase * ay, rate + phase * angular]))

    def _step_length(self, now):
        """Time since the last tick, clipped to ``MAX_STEP_S``; counts missed ticks."""
        if self.last_tick_time is None:
            elapsed = self.period
        else:
            # Nanoseconds, not rclpy's Time difference (a Duration built for every robot's tick).
            elapsed = (now.nanoseconds - self.last_tick_time.nanoseconds) * 1e-9
        self.last_tick_time = now
        if elapsed > 1.5 * self.period:
            self.missed_ticks += int(round(elapsed / self.period)) - 1
        return min(max(elapsed, 0.0), MAX_STEP_S)

    def _reference_for(self, now, state_time):
        """``(pose, velocity, acceleration)`` of the reference at ``state_time`` if the accepted
        one is fresh at ``now``, else ``(None, None, None)`` (hold); logs when that changes.
        The acceleration (for the controller's feedforward lead) is that of the last two
        accepted references."""
        fresh = self.reference_is_fresh(now)
        if fresh != self.reference_was_fresh:
            self.reference_was_fresh = fresh
            self.get_logger().info('reference received: tracking' if fresh else
                                   'no fresh reference: holding still')
        if not fresh:
            return None, None, None
        return (*self.current_reference(state_time), self.reference_acceleration)

    def _on_tick(self):
        """A tick on this robot's own timer (:meth:`tick_steps` with its core)."""
        run_alone(self.tick_steps, self.get_clock().now())

    def tick_steps(self, now):
        """The tick at ``now`` as a generator: yields ``(core, (reference_pose,
        reference_velocity, dt, acceleration))`` unless there is nothing to step, takes the
        core step's result and publishes it. A container's tick group
        (:class:`omni_robot.tick_group.TickGroup`) steps its robots' cores together between
        the two."""
        dt = self._step_length(now)
        self.ticks += 1
        self._apply_due_plant_changes(now)
        self._restart_noise_if_due(now)
        if dt <= 0.0:
            return
        # The step moves the plant over [last tick, now]. As on a real robot (and behind an
        # external base), its command uses what had arrived by the last tick: the reference
        # moved to that tick and the gains of then, never what came during the step.
        (reference_pose, reference_velocity, acceleration), gains = self.inputs_at_last_tick
        self.inputs_at_last_tick = (self._reference_for(now, now), self.controller_gains)
        self._apply_gains(gains)
        result = yield self.core, (reference_pose, reference_velocity, dt, acceleration)
        self.was_holding = result.holding
        self._publish(stamp_from_ns(now.nanoseconds), result, dt)

    def _on_odom(self, msg):
        """External base: fuse its pose, answer with the command (see the module docstring)."""
        try:
            if msg.child_frame_id != self.base_frame:
                raise MessageRejected('wrong_frame', f'child_frame_id {msg.child_frame_id!r} '
                                      f'is not {self.base_frame!r}')
            odom_pose, _ = pose_velocity_from_odometry(msg, frame_id=self.odom_frame)
            stamp_s = stamp_to_seconds(msg.header.stamp)
            if self.last_odom_s is not None and stamp_s <= self.last_odom_s:
                raise MessageRejected('out_of_order', f'stamp {stamp_s:.6f} s is not after the '
                                      f'last odom ({self.last_odom_s:.6f} s)')
        except MessageRejected as error:
            self._reject('odom', error)
            return
        measurement = compose_pose(self.initial_pose, odom_pose)
        first = self.core is None
        if first:
            self.core = ExternalBaseCore(self.config, measurement)
            self._apply_gains(self.controller_gains)
        dt = self.period if first else stamp_s - self.last_odom_s
        if dt > 1.5 * self.period:
            self.missed_ticks += int(round(dt / self.period)) - 1
        self.last_odom_s = stamp_s
        self.ticks += 1
        state_time = rclpy_time_from_seconds(stamp_s, self.get_clock().clock_type)
        reference_pose, reference_velocity, acceleration = self._reference_for(
            self.get_clock().now(), state_time)
        command = self.core.step(measurement, reference_pose, reference_velocity,
                                 min(dt, MAX_STEP_S), first, acceleration)
        self.was_holding = command.holding
        estimate = self.core.filter.state
        # The broadcast and /cmd keep the simulated robot's contract: the estimate at this
        # stamp with the command that moved the robot there (u(k-1)) and its expected velocity,
        # the pairs the tuner identifies the plant from; the base gets the new command u(k).
        applied, expected = self.previous_command
        stamp = msg.header.stamp
        try:
            self.odom_pub.publish(odometry_to_cdr(stamp, self.robot_name, estimate, expected,
                                                  self.core.filter.covariance))
        finally:  # an in-process reader that raised does not cost the tick's other messages
            self.cmd_pub.publish(twist_stamped_to_cdr(stamp, applied))
            self.cmd_vel_pub.publish(twist_stamped_to_cdr(
                stamp, world_to_body(estimate[2], command.velocity), self.base_frame))
            self.previous_command = (command.velocity, command.expected)
            self.published += 1

    def health(self):
        """Tracking or holding, reference age, ticks, rejected inputs, current gains."""
        now = self.get_clock().now()
        age = self.reference_age(now)
        if self.core is None:
            return Health(WARN, "waiting for the base's first odom message", {
                'ticks': 0, **rejected_values(self.rejected)})
        controller = self.core.controller
        values = {'state': 'holding' if self.was_holding else 'tracking',
                  'reference_age_s': age, 'ticks': self.ticks, 'published': self.published,
                  'missed_ticks': self.missed_ticks, 'gain_updates': self.gain_updates,
                  **rejected_values(self.rejected), **rejected_values(self.gate.rejected, 'gated'),
                  'kp': np.round(controller.kp, 4).tolist(),
                  'ki': np.round(controller.ki, 4).tolist(),
                  'kd': np.round(controller.kd, 4).tolist(),
                  'plant_gain': np.round(controller.plant_gain, 4).tolist(),
                  'lead_s': np.round(controller.lead, 4).tolist()}
        if self.was_holding:
            return Health(WARN, 'holding still: no fresh reference', values)
        return Health(OK, 'tracking', values)

    def on_shutdown(self):
        """Say how many ticks were published and missed (the runner calls this at exit)."""
        self.get_logger().info(f'published {self.published} ticks, missed {self.missed_ticks}; '
                               f'rejected {dict(self.rejected)}')

    def _publish(self, stamp, result, dt):
        # The broadcast velocity is what the filter predicted with: the command times the
        # identified plant gain (the command itself on a nominal robot).
        try:
            self.odom_pub.publish(odometry_to_cdr(stamp, self.robot_name, result.estimate,
                                                  result.expected_velocity, result.covariance))
        finally:  # an in-process reader that raised does not cost the tick's other messages
            self.cmd_pub.publish(twist_stamped_to_cdr(stamp, result.velocity_command))
            self.truth_pub.publish(odometry_to_cdr(stamp, self.robot_name, result.true_pose,
                                                   result.true_velocity))
            self.wheel_angles += dt * result.applied_wheel_speeds
            if self.wheel_pub.get_subscription_count() > 0:  # for observers only
                self.wheel_pub.publish(wheel_state_to_cdr(stamp, self.wheel_angles,
                                                          result.applied_wheel_speeds))
            self.published += 1


def rclpy_time_from_seconds(seconds, clock_type):
    """An ``rclpy.time.Time`` of ``seconds`` on ``clock_type``."""
    return Time(nanoseconds=int(round(seconds * 1e9)), clock_type=clock_type)


def main(args=None):
    """Entry point of ``ros2 run omni_robot robot``."""
    return run_node(RobotNode, 'robot', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
