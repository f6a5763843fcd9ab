"""ROS 2 node publishing bad and forged messages on every input topic of a formation.

``ros2 run formation_broadcast formation_fuzzer --ros-args -p robots:="[leader, follower_1]"
-p rate_hz:=180.0 -p duration:=8.0 -p seed:=1 [-p start_at:=CLOCK_S]``

A test tool (``scripts/fuzz.sh``), never part of a run. Each message it publishes is of a
seeded random kind, names a seeded random robot of ``robots`` and goes to
``/formation/odom`` (the broadcast), ``/<robot>/reference`` or ``/<robot>/gains``:

* malformed: NaN, infinity, 1e300, a zero quaternion, a wrong frame, an unknown robot, a
  NaN covariance, empty, short, NaN or negative gains;
* well formed but impossible: a pose anywhere in a 100 m square (mutually inconsistent,
  in the right frame), a speed of 50 m/s, a stamp an hour ahead, zero or an hour old.

It starts at its first tick at or after the clock time ``start_at`` (0: its first tick), so
that a slow start of its process does not move the fuzz. From then on it keeps ``rate_hz``
on average: a tick that came late sends the messages it owes, up to ``MAX_BURST``. After
``duration`` seconds (0: until stopped) it stops publishing, logs what it sent and writes
it, with the clock times of its first and last message, to ``output`` (JSON) when set.
"""

import json
import math
import sys

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray

from omni_robot.messages import fill_odometry, make_gains_message
from omni_robot.node_runner import run_node
from omni_robot.robot_node import BROADCAST_TOPIC
from omni_robot.ros_params import ParamSpec, declare_all

PARAMETERS = [
    ParamSpec('robots', ['leader', 'follower_1', 'follower_2'], 'Robots the messages name',
              read_only=True),
    ParamSpec('rate_hz', 180.0, 'Messages per second', (1.0, 10000.0), read_only=True),
    ParamSpec('duration', 8.0, 'Seconds of fuzzing (0 = until stopped)', (0.0, 1e6),
              read_only=True),
    ParamSpec('seed', 1, 'Seed of the kinds, robots and values', (0, 2**31 - 1), read_only=True),
    ParamSpec('start_at', 0.0, 'Clock time (s) of the first message; 0 = the first tick',
              (0.0, 1e12), read_only=True),
    ParamSpec('output', '', 'JSON file of the counts sent (written at the end)', read_only=True),
]
RELIABLE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Kinds of bad Odometry, sent on the broadcast and on the references.
ODOMETRY_KINDS = ('nan', 'inf', 'huge', 'zero_quaternion', 'wrong_frame', 'unknown_robot',
                  'nan_covariance', 'far_pose', 'far_pose', 'far_pose', 'too_fast',
                  'future_stamp', 'zero_stamp', 'ancient_stamp')
#: Kinds of bad gains messages.
GAINS_KINDS = ('empty', 'short', 'nan_gain', 'negative_gain')
#: Most messages one tick sends to catch up with ``rate_hz`` after a late tick.
MAX_BURST = 10


def messages_due(rate_hz, elapsed_s, sent, max_burst=MAX_BURST):
    """Messages a tick sends: what keeps ``rate_hz`` since the start, at most ``max_burst``.

    One message is due at each multiple of ``1 / rate_hz`` from the start, the start included.

    Examples
    --------
    >>> messages_due(180.0, 0.1, 15)  # 19 due by now (t = 0, 1/180, ..., 18/180), 15 sent
    4
    >>> messages_due(180.0, 1.0, 0)  # a second late: capped
    10
    """
    owed = int(math.floor(rate_hz * elapsed_s + 1e-9)) + 1 - sent
    return max(0, min(owed, max_burst))


def random_pose(rng):
    """A finite pose anywhere in a 100 m square, any heading."""
    return np.array([*rng.uniform(-50.0, 50.0, 2), rng.uniform(-math.pi, math.pi)])


def bad_odometry(kind, name, now_s, rng, msg=None):
    """An Odometry message of ``kind`` (see the module docstring) naming ``name``."""
    msg = msg or Odometry()
    velocity = np.array([*rng.uniform(-1.0, 1.0, 2), rng.uniform(-2.0, 2.0)])
    stamp_s = {'future_stamp': now_s + 3600.0, 'zero_stamp': 0.0,
               'ancient_stamp': now_s - 3600.0}.get(kind, now_s)
    fill_odometry(msg, msg.header.stamp, name, random_pose(rng), velocity)
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(stamp_s % 1.0 * 1e9)
    if kind in ('nan', 'inf', 'huge'):
        msg.pose.pose.position.x = {'nan': math.nan, 'inf': math.inf, 'huge': 1e300}[kind]
    elif kind == 'zero_quaternion':
        msg.pose.pose.orientation.z = msg.pose.pose.orientation.w = 0.0
    elif kind == 'wrong_frame':
        msg.header.frame_id = 'map'
    elif kind == 'unknown_robot':
        msg.child_frame_id = 'intruder'
    elif kind == 'nan_covariance':
        msg.pose.covariance[0] = math.nan
    elif kind == 'too_fast':
        msg.twist.twist.linear.x = 50.0
    return msg


def bad_gains(kind, rng):
    """A gains message of ``kind``."""
    if kind == 'empty':
        return Float64MultiArray()
    if kind == 'short':
        return Float64MultiArray(data=rng.uniform(0.0, 10.0, 4).tolist())
    gains = [rng.uniform(0.1, 10.0, 3), rng.uniform(0.0, 5.0, 3), rng.uniform(0.0, 0.5, 3)]
    gains[int(rng.integers(3))][int(rng.integers(3))] = math.nan if kind == 'nan_gain' else -1.0
    return make_gains_message(*gains)


class FuzzerNode(Node):
    """Publishes one bad message per tick; see the module docstring."""

    def __init__(self, node_name='formation_fuzzer', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        self.robots = [r for r in self.params['robots'] if r]
        if not self.robots:
            raise ValueError('robots must name at least one robot')
        self.rng = np.random.default_rng(self.params['seed'])
        self.broadcast = self.create_publisher(Odometry, BROADCAST_TOPIC,
                                               qos_profile_sensor_data)
        self.references = {r: self.create_publisher(Odometry, f'{r}/reference',
                                                    qos_profile_sensor_data)
                           for r in self.robots}
        self.gains = {r: self.create_publisher(Float64MultiArray, f'{r}/gains', RELIABLE_QOS)
                      for r in self.robots}
        self.sent = {}
        self.total = 0
        self.started_s = None
        self.last_s = None
        self.done = False
        self.timer = self.create_timer(1.0 / self.params['rate_hz'], self._on_tick)
        start = (f'clock {self.params["start_at"]:.3f} s' if self.params['start_at']
                 else 'its first tick')
        self.get_logger().info(f'ready: {self.robots} at {self.params["rate_hz"]:g} '
                               f'messages/s for {self.params["duration"]:g} s, from {start}')

    def _on_tick(self):
        now_s = self.get_clock().now().nanoseconds * 1e-9
        if now_s < self.params['start_at']:
            return
        if self.started_s is None:
            self.started_s = now_s
            self.get_logger().info(f'fuzzing started at clock {now_s:.3f} s')
        elapsed_s = now_s - self.started_s
        if self.params['duration'] and elapsed_s >= self.params['duration']:
            self._finish()
            return
        for _ in range(messages_due(self.params['rate_hz'], elapsed_s, self.total)):
            self._publish_one(now_s)
        self.last_s = now_s

    def _publish_one(self, now_s):
        robot = self.robots[int(self.rng.integers(len(self.robots)))]
        target = int(self.rng.integers(3))
        if target == 2:
            kind = GAINS_KINDS[int(self.rng.integers(len(GAINS_KINDS)))]
            self.gains[robot].publish(bad_gains(kind, self.rng))
            topic = self.gains[robot].topic_name
        else:
            kind = ODOMETRY_KINDS[int(self.rng.integers(len(ODOMETRY_KINDS)))]
            publisher = self.broadcast if target == 0 else self.references[robot]
            publisher.publish(bad_odometry(kind, robot, now_s, self.rng))
            topic = publisher.topic_name
        key = f'{topic} {kind}'
        self.sent[key] = self.sent.get(key, 0) + 1
        self.total += 1

    def _finish(self):
        if self.done:
            return
        self.done = True
        self.timer.cancel()
        self.get_logger().info(f'sent {self.total} bad messages; done')
        if self.params['output']:
            with open(self.params['output'], 'w', encoding='utf-8') as stream:
                json.dump({'total': self.total, 'seconds': self.params['duration'],
                           'started_s': self.started_s, 'last_message_s': self.last_s,
                           'sent': dict(sorted(self.sent.items()))}, stream, indent=2)

    def on_shutdown(self):
        """Write the counts if stopped before the end (the runner calls this at exit)."""
        self._finish()


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast formation_fuzzer``."""
    return run_node(FuzzerNode, 'formation_fuzzer', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
