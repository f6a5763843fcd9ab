"""ROS 2 node simulating an omni base behind body-frame cmd_vel and odom.

The interface is the one ros2_controllers' ``omni_wheel_drive_controller`` and gz-sim's
mecanum plugin expose: body-frame ``cmd_vel`` in, ``odom`` out.

``ros2 run omni_robot base_sim --ros-args -p name:=leader -p initial_pose:="[1.25, -0.5, 0.0]"``

Subscribes ``/<name>/cmd_vel`` (``geometry_msgs/TwistStamped`` in ``<name>/base_link``: linear
x, y and angular z used; a command older than ``cmd_vel_timeout`` brakes the base: zero wheel
speeds). Publishes at ``rate_hz``: ``/<name>/odom`` (``nav_msgs/Odometry``, the measured pose
in ``<name>/odom`` — the frame the base started in — and the body-frame twist of its wheel
encoders through the nominal kinematics), ``/<name>/ground_truth`` (world frame) and
``/<name>/wheel_speeds``. The plant and sensor are the project's (eq. 12-14, lag, slip,
noise; the noise restarts from ``seed`` at the trajectory's t = 0 on the latched
``/formation/trajectory_clock``, as a simulated robot's does); the parameter names of the
geometry follow omni_wheel_drive_controller.
"""

from collections import Counter
import math
import sys

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from omni_robot.diagnostics import OK, WARN, DiagnosticsReporter, Health, rejected_values
from omni_robot.kinematics import (OmniGeometry, relative_pose, velocity_from_wheel_speeds,
                                   wheel_speeds_from_velocity, body_to_world)
from omni_robot.log_throttle import WarningThrottle
from omni_robot.messages import (MessageRejected, body_twist_from_message, clock_origin_ns,
                                 make_odometry, make_wheel_state, stamp_to_seconds)
from omni_robot.naming import robot_names
from omni_robot.node_runner import run_node
from omni_robot.plant import OmniPlant, PlantConfig
from omni_robot.robot_core import NoiseRestart
from omni_robot.robot_node import LATCHED_QOS, PLANT_PARAMETERS, TRAJECTORY_CLOCK_TOPIC
from omni_robot.ros_params import ParamSpec, declare_all
from omni_robot.sensor import PoseSensor

ODOM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Longest step integrated at once (s), as for the robot node.
MAX_STEP_S = 0.25

PARAMETERS = [
    ParamSpec('name', '', "Robot name: its topics' prefix and frames ('': from the namespace "
              'or node name, see omni_robot.naming)', read_only=True),
    ParamSpec('initial_pose', [0.0, 0.0, 0.0], 'True start pose in the world [x m, y m, '
              'theta rad]; the odom frame starts here', read_only=True),
    ParamSpec('rate_hz', 50.0, 'Simulation and odom rate', (1.0, 1000.0), read_only=True),
    ParamSpec('wheel_radius', 0.0508, 'Nominal wheel radius (m)', (1e-3, 1.0), read_only=True),
    ParamSpec('robot_radius', 0.25, 'Centre-to-wheel distance (m), the paper\'s L',
              (1e-3, 10.0), read_only=True),
    ParamSpec('wheel_offset', math.pi / 4, 'Angle of the first wheel (rad), the paper\'s '
              'delta', (-math.pi, math.pi), read_only=True),
    ParamSpec('cmd_vel_timeout', 0.5, 'A command older than this brakes the base (s)',
              (0.001, 60.0), read_only=True),
    *PLANT_PARAMETERS,
]


def base_geometry(values):
    """The base's nominal OmniGeometry from its parameters."""
    return OmniGeometry(wheel_radius=values['wheel_radius'], half_length=values['robot_radius'],
                        delta=values['wheel_offset'])


class BaseSimNode(Node):
    """A simulated omni base; see the module docstring for its topics."""

    def __init__(self, node_name='base_sim', **kwargs):
        super().__init__(node_name, **kwargs)
        self.warnings = WarningThrottle(self.get_logger())
        self.params = declare_all(self, PARAMETERS)
        self.names = robot_names(self.params['name'], self.get_namespace(), self.get_name())
        name = self.robot_name = self.names.robot
        self.base_frame, self.odom_frame = f'{name}/base_link', f'{name}/odom'
        self.geometry = base_geometry(self.params)
        true_geometry = OmniGeometry(
            wheel_radius=self.geometry.wheel_radius * self.params['plant_wheel_radius_scale'],
            half_length=self.geometry.half_length, delta=self.geometry.delta)
        self.rng = np.random.default_rng(self.params['seed'])
        self.initial_pose = np.asarray(self.params['initial_pose'], dtype=float)
        self.plant = OmniPlant(PlantConfig(
            geometry=true_geometry, max_wheel_speed=self.params['max_wheel_speed'],
            motor_time_constant=self.params['motor_time_constant'], slip=self.params['slip'],
            wheel_speed_noise_std=self.params['wheel_speed_noise_std']),
            self.initial_pose, self.rng)
        self.sensor = PoseSensor(self.params['sensor_sigma_xy'], self.params['sensor_sigma_theta'])
        self.period = 1.0 / self.params['rate_hz']
        self.command = None            # (body velocity, stamp_s)
        self.rejected = Counter()
        self.ticks = self.missed_ticks = self.braking_ticks = self.late_ticks = 0
        self.last_tick = None
        self.last_odom_s = None
        self.wheel_angles = np.zeros(4)
        own = self.names.own
        self.odom_pub = self.create_publisher(Odometry, own('odom'), ODOM_QOS)
        self.truth_pub = self.create_publisher(Odometry, own('ground_truth'),
                                               qos_profile_sensor_data)
        self.wheel_pub = self.create_publisher(JointState, own('wheel_speeds'),
                                               qos_profile_sensor_data)
        topic = self.create_subscription(TwistStamped, own('cmd_vel'), self._on_cmd_vel,
                                         qos_profile_sensor_data).topic_name
        self.noise_restart = NoiseRestart(self.params['seed'])
        self.create_subscription(Header, self.names.shared(TRAJECTORY_CLOCK_TOPIC),
                                 self._on_trajectory_clock, LATCHED_QOS)
        self.create_timer(self.period, self._on_tick)
        self.diagnostics = DiagnosticsReporter(self, 'base_sim', name, self.health)
        self.get_logger().info(f'base {name!r} at {self.initial_pose.tolist()}, '
                               f'{self.params["rate_hz"]:g} Hz; braking until a command '
                               f'arrives on {topic}')

    def _on_trajectory_clock(self, msg):
        origin_ns = clock_origin_ns(msg)
        if origin_ns is None:
            self.rejected['bad_clock'] += 1
            return
        self.noise_restart.set_origin(origin_ns)

    def _now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_cmd_vel(self, msg):
        try:
            velocity = body_twist_from_message(msg, self.base_frame)
            stamp_s = stamp_to_seconds(msg.header.stamp)
            age = self._now_s() - stamp_s
            if age > self.params['cmd_vel_timeout']:
                raise MessageRejected('stale', f'stamped {age:.3f} s ago')
        except MessageRejected as error:
            self.rejected[error.reason] += 1
            self.warnings.warning('rejected', 2.0, f'rejected cmd_vel ({error}); '
                                  f'{sum(self.rejected.values())} so far')
            return
        self.command = (velocity, stamp_s)

    def command_is_fresh(self, now_s):
        """Whether the latest command is at most ``cmd_vel_timeout`` old by its stamp."""
        return self.command is not None and \
            now_s - self.command[1] <= self.params['cmd_vel_timeout']

    def wheel_command(self, now_s):
        """Wheel speeds of the base's inverse kinematics for the command, or zero (brake).

        A tick whose command is older than the last odom message is counted as late: the
        answer to that odom did not arrive within one period (the command is a period stale).
        """
        if not self.command_is_fresh(now_s):
            self.braking_ticks += 1
            return np.zeros(4)
        if self.last_odom_s is not None and self.command[1] < self.last_odom_s - 1e-6:
            self.late_ticks += 1
        return wheel_speeds_from_velocity(0.0, self.command[0], self.geometry)

    def _on_tick(self):
        now = self.get_clock().now()
        elapsed = self.period if self.last_tick is None else \
            (now - self.last_tick).nanoseconds * 1e-9
        self.last_tick = now
        if elapsed > 1.5 * self.period:
            self.missed_ticks += int(round(elapsed / self.period)) - 1
        dt = min(elapsed, MAX_STEP_S)
        if dt <= 0.0:
            return
        self.ticks += 1
        rng = self.noise_restart.due(now.nanoseconds)
        if rng is not None:  # as the robot node's RobotCore does (NoiseRestart)
            self.rng = self.plant.rng = rng
            self.get_logger().info(f'noise restarted from seed {self.params["seed"]} at the '
                                   "trajectory's t = 0")
        applied = self.plant.step(self.wheel_command(now.nanoseconds * 1e-9), dt)
        self._publish(now.to_msg(), applied, dt)
        self.last_odom_s = now.nanoseconds * 1e-9

    def _publish(self, stamp, applied, dt):
        measured = self.sensor.measure(self.plant.pose, self.rng)
        odom_pose = relative_pose(self.initial_pose, measured)
        encoders = velocity_from_wheel_speeds(0.0, applied, self.geometry)
        self.odom_pub.publish(make_odometry(stamp, self.base_frame, odom_pose,
                                            body_to_world(odom_pose[2], encoders),
                                            frame_id=self.odom_frame))
        self.truth_pub.publish(make_odometry(stamp, self.robot_name, self.plant.pose,
                                             self.plant.velocity))
        self.wheel_angles += dt * applied
        self.wheel_pub.publish(make_wheel_state(stamp, self.wheel_angles, applied))

    def health(self):
        """Driving or braking, ticks, rejected commands."""
        values = {'ticks': self.ticks, 'missed_ticks': self.missed_ticks,
                  'braking_ticks': self.braking_ticks, 'late_command_ticks': self.late_ticks,
                  **rejected_values(self.rejected)}
        if not self.command_is_fresh(self._now_s()):
            return Health(WARN, 'braking: no fresh cmd_vel', values)
        return Health(OK, 'driving', values)

    def on_shutdown(self):
        """Say what the base did (the runner calls this at exit)."""
        self.get_logger().info(f'{self.ticks} ticks, {self.braking_ticks} braking, '
                               f'{self.late_ticks} with a late command, missed '
                               f'{self.missed_ticks}; rejected {dict(self.rejected)}')


def main(args=None):
    """Entry point of ``ros2 run omni_robot base_sim``."""
    return run_node(BaseSimNode, 'base_sim', args, parameters=PARAMETERS,
                    summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
