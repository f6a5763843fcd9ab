"""ROS 2 node publishing the leader's reference from a trajectory core.

``ros2 run formation_broadcast leader_trajectory --ros-args -p scenario_file:=FILE``

Publishes ``/<robot>/reference`` (nav_msgs/Odometry: pose ``s_r(t)`` and
feedforward world velocity ``s_r_dot(t)``) at ``rate_hz``. Time ``t`` counts from
``start_delay`` after the node's first tick (nothing is published before), or from
``time_origin`` (clock seconds) when set. With ``wait_for_subscribers`` the first tick
waits until that many subscribers of the reference matched, so that nobody (robot,
monitor, recorder) misses ``t = 0``, and with ``wait_for_clock_subscribers`` until that
many subscribed to the clock below. The clock time of trajectory time 0 is latched on
``/formation/trajectory_clock`` (``std_msgs/Header``), so that a follower taking over the
lead continues the same trajectory at the same time, the robots restart their noise at
``t = 0`` and followers with ``start_with_trajectory`` start then: with a ``start_delay``
the clock reaches them before ``t = 0`` and the formation starts on one tick.
"""

import os
import sys

import yaml
from ament_index_python.packages import get_package_share_directory
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.time import Time
from std_msgs.msg import Header

from formation_broadcast.scenario import TRAJECTORY_CLOCK_TOPIC
from formation_broadcast.trajectories import TrajectoryConfigError, trajectory_from_config
from omni_robot.diagnostics import OK, WARN, DiagnosticsReporter, Health
from omni_robot.messages import odometry_to_cdr
from omni_robot.node_runner import run_node
from omni_robot.ros_params import ParamSpec, declare_all
from omni_robot.sim_time import clock_started

LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def default_scenario_file():
    """The installed circle scenario."""
    share = get_package_share_directory('formation_broadcast')
    return os.path.join(share, 'config', 'scenarios', 'circle.yaml')


PARAMETERS = [
    ParamSpec('scenario_file', '', 'Scenario YAML whose `trajectory` is followed '
              '(default: the installed circle)', read_only=True),
    ParamSpec('trajectory', '', 'Trajectory as an inline YAML mapping; overrides scenario_file',
              read_only=True),
    ParamSpec('robot', 'leader', 'Robot whose reference is published', read_only=True),
    ParamSpec('rate_hz', 50.0, 'Publish rate', (0.1, 1000.0), read_only=True),
    ParamSpec('time_origin', 0.0, 'Clock time (s) of trajectory time 0; 0 = first tick',
              (0.0, 1e10), read_only=True),
    ParamSpec('time_offset', 0.0, 'Trajectory time at the origin (s)', (-1e6, 1e6),
              read_only=True),
    ParamSpec('wait_for_subscribers', 0, 'Start the trajectory clock only once this many '
              'subscribers of the reference matched (robot, monitor, recorder...)', (0, 1000),
              read_only=True),
    ParamSpec('wait_for_clock_subscribers', 0, 'And once this many subscribers of the '
              'trajectory clock matched (the robots and followers that start with it)',
              (0, 1000), read_only=True),
    ParamSpec('start_delay', 0.0, 'Trajectory time 0 falls this long after the wait (s): the '
              'latched clock reaches every node before it', (0.0, 60.0), read_only=True),
    ParamSpec('wait_timeout', 10.0, 'Start anyway after waiting this long (s)', (0.0, 3600.0),
              read_only=True),
]


def load_trajectory_config(scenario_file, inline):
    """Trajectory mapping from an inline YAML string or a scenario file's ``trajectory``."""
    if inline:
        try:
            return yaml.safe_load(inline)
        except yaml.YAMLError as error:
            raise TrajectoryConfigError(f'parameter trajectory is not YAML: {error}') from None
    path = scenario_file or default_scenario_file()
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except OSError as error:
        raise TrajectoryConfigError(f'cannot read scenario_file {path}: {error.strerror}') from None
    if not isinstance(data, dict) or 'trajectory' not in data:
        raise TrajectoryConfigError(f'scenario_file {path} has no trajectory field')
    return data['trajectory']


class LeaderTrajectoryNode(Node):
    """Publishes ``s_r(t)`` and ``s_r_dot(t)`` for one robot."""

    def __init__(self, node_name='leader_trajectory', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        config = load_trajectory_config(self.params['scenario_file'], self.params['trajectory'])
        self.trajectory = trajectory_from_config(config)
        self.trajectory_type = config.get('type')
        self.origin = self.params['time_origin'] or None
        self.wait_started = None
        topic = f'{self.params["robot"]}/reference'
        self.publisher = self.create_publisher(Odometry, topic, qos_profile_sensor_data)
        self.clock_pub = self.create_publisher(Header, TRAJECTORY_CLOCK_TOPIC, LATCHED_QOS)
        if self.origin is not None:
            self._publish_clock()
        self.ticks = 0
        self.timer = self.create_timer(1.0 / self.params['rate_hz'], self._on_tick)
        self.diagnostics = DiagnosticsReporter(self, 'trajectory', self.params['robot'],
                                               self.health)
        self.get_logger().info(f'publishing {config.get("type")} trajectory on '
                               f'{self.publisher.topic_name} at '
                               f'{self.params["rate_hz"]:g} Hz')

    def trajectory_time(self, now_s):
        """Trajectory time at clock time ``now_s`` (the first call fixes the origin if unset,
        ``start_delay`` after ``now_s``)."""
        if self.origin is None:
            self.origin = now_s + self.params['start_delay']
            self.get_logger().info(f'trajectory clock started at {self.origin:.3f} s '
                                   f'({self.params["start_delay"]:g} s from now) with '
                                   f'{self.publisher.get_subscription_count()} subscribers '
                                   f'({self.clock_pub.get_subscription_count()} of the clock)')
            self._publish_clock()
        return now_s - self.origin + self.params['time_offset']

    def _publish_clock(self):
        """Latch the clock time of trajectory time 0 (``origin - time_offset``); a time before
        the clock's zero (a simulated clock started later than ``time_offset``) cannot be
        stamped: it is not published, and successors cannot take this trajectory over."""
        zero_s = self.origin - self.params['time_offset']
        if zero_s <= 0.0:
            self.get_logger().error(
                f'trajectory time 0 falls at clock time {zero_s:.3f} s, before the clock '
                'started: the trajectory clock is not published (no handover to a successor)')
            return
        self.clock_pub.publish(Header(stamp=Time(nanoseconds=round(zero_s * 1e9)).to_msg(),
                                      frame_id=str(self.trajectory_type)))

    def health(self):
        """Waiting for subscribers or publishing, with the trajectory time."""
        values = {'ticks': self.ticks,
                  'subscribers': self.publisher.get_subscription_count()}
        if self.origin is None:
            return Health(WARN, 'waiting for subscribers before starting the clock', values)
        values['trajectory_time_s'] = self.trajectory_time(
            self.get_clock().now().nanoseconds * 1e-9)
        if values['trajectory_time_s'] < self.params['time_offset']:
            return Health(OK, 'starting after start_delay', values)
        return Health(OK, 'publishing', values)

    def _waiting(self, now_s):
        """True while fewer than ``wait_for_subscribers`` subscribers of the reference, or
        fewer than ``wait_for_clock_subscribers`` of the trajectory clock, matched (bounded)."""
        wanted = (self.params['wait_for_subscribers'], self.params['wait_for_clock_subscribers'])
        if self.origin is not None or wanted == (0, 0):
            return False
        if self.wait_started is None:
            self.wait_started = now_s
        matched = (self.publisher.get_subscription_count(),
                   self.clock_pub.get_subscription_count())
        if all(m >= w for m, w in zip(matched, wanted)):
            return False
        if now_s - self.wait_started > self.params['wait_timeout']:
            self.get_logger().warning(
                f'{matched[0]} of {wanted[0]} reference subscribers and {matched[1]} of '
                f'{wanted[1]} clock subscribers after {self.params["wait_timeout"]:g} s: '
                'starting anyway')
            return False
        return True

    def _on_tick(self):
        now = self.get_clock().now()
        if not clock_started(now.nanoseconds) or self._waiting(now.nanoseconds * 1e-9):
            return
        time_s = self.trajectory_time(now.nanoseconds * 1e-9)
        if time_s < self.params['time_offset']:  # before the origin (start_delay)
            return
        pose, velocity = self.trajectory.sample(time_s)
        self.publisher.publish(odometry_to_cdr(now.to_msg(), self.params['robot'], pose,
                                               velocity))
        self.ticks += 1


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast leader_trajectory``."""
    return run_node(LeaderTrajectoryNode, 'leader_trajectory', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
