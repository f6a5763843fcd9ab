"""ROS 2 node republishing a bag with its original timing.

``ros2 run formation_broadcast replayer --ros-args -p bag:=DIR [-p rate:=1.0] [-p loop:=false]
[-p topics:=[...]] [-p start_offset:=0.0] [-p clock:=false]``

Messages go out in log-time order, each when ``(log_time - start) / rate`` has
elapsed on the node's clock, on publishers whose QoS is the first recorded
offer of the topic. ``clock:=true`` also publishes ``/clock`` with the bag time.
``done`` turns true when the last message went out (without ``loop``).
"""

from collections import Counter
import sys

import yaml
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from formation_broadcast.bag import BagError, read_channels, read_messages
from formation_broadcast.recorder_node import message_class
from omni_robot.node_runner import run_node
from omni_robot.ros_params import ParamSpec, declare_all

PARAMETERS = [
    ParamSpec('bag', '', 'Bag directory or .mcap file to play', read_only=True),
    ParamSpec('rate', 1.0, 'Playback speed factor', (0.01, 100.0), read_only=True),
    ParamSpec('loop', False, 'Start again at the end', read_only=True),
    ParamSpec('topics', [''], 'Topics to play ([""] = all)', read_only=True),
    ParamSpec('start_offset', 0.0, 'Skip this many seconds of the bag', (0.0, 1e9),
              read_only=True),
    ParamSpec('clock', False, 'Publish /clock with the bag time', read_only=True),
    ParamSpec('tick_period', 0.002, 'How often due messages are sent (s)', (0.0005, 0.1),
              read_only=True),
]

_POLICIES = {
    'reliable': ReliabilityPolicy.RELIABLE, 'best_effort': ReliabilityPolicy.BEST_EFFORT,
    'volatile': DurabilityPolicy.VOLATILE, 'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
}


def recorded_qos(metadata):
    """The publisher QoS of a topic from its channel's ``offered_qos_profiles``."""
    text = metadata.get('offered_qos_profiles', '')
    profiles = yaml.safe_load(text) if text else []
    if not profiles:
        return QoSProfile(depth=10)
    first = profiles[0]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(int(first.get('depth', 10)), 1),
                      reliability=_POLICIES.get(first.get('reliability'),
                                                ReliabilityPolicy.RELIABLE),
                      durability=_POLICIES.get(first.get('durability'),
                                               DurabilityPolicy.VOLATILE))


class ReplayerNode(Node):
    """Plays a bag back onto the graph."""

    def __init__(self, node_name='replayer', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        if not self.params['bag']:
            raise BagError('parameter bag is required (a bag directory or .mcap file)')
        wanted = [t for t in self.params['topics'] if t] or None
        channels = read_channels(self.params['bag'])
        self.publishers_ = {}
        self.skipped = Counter()
        for topic, (type_name, metadata) in channels.items():
            if wanted is None or topic in wanted:
                try:
                    message_type = message_class(type_name)
                except (ImportError, AttributeError, ValueError):
                    self.get_logger().warning(f'not playing {topic}: unknown type {type_name!r}')
                    continue
                self.publishers_[topic] = self.create_publisher(
                    message_type, topic, recorded_qos(metadata))
        self.messages = []
        for message in read_messages(self.params['bag'], wanted):
            if message[0] in self.publishers_:
                self.messages.append(message)
            else:
                self.skipped[(message[0], 'unknown_type')] += 1
        if not self.messages:
            raise BagError(f'{self.params["bag"]}: no messages to play')
        start = self.messages[0][2] + int(self.params['start_offset'] * 1e9)
        self.messages = [m for m in self.messages if m[2] >= start]
        self.bag_start = start
        self.clock_pub = self.create_publisher(Clock, '/clock', 10) \
            if self.params['clock'] else None
        self.index = 0
        self.published = 0
        self.done = False
        self.started_ns = None
        self.create_timer(self.params['tick_period'], self._on_tick)
        self.get_logger().info(f'playing {len(self.messages)} messages on '
                               f'{len(self.publishers_)} topics at rate {self.params["rate"]:g}'
                               + (f'; skipping {dict(self.skipped)}' if self.skipped else ''))

    def _on_tick(self):
        if self.done:
            return
        now = self.get_clock().now().nanoseconds
        if self.started_ns is None:
            self.started_ns = now
        bag_time = self.bag_start + int((now - self.started_ns) * self.params['rate'])
        while self.index < len(self.messages) and self.messages[self.index][2] <= bag_time:
            topic, _, _, _, data = self.messages[self.index]
            self.publishers_[topic].publish(data)
            self.index += 1
            self.published += 1
        if self.clock_pub is not None:
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(bag_time, 1_000_000_000)
            self.clock_pub.publish(clock)
        if self.index >= len(self.messages):
            if self.params['loop']:
                self.index, self.started_ns = 0, None
            else:
                self.done = True
                self.get_logger().info(f'played {self.published} messages')


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast replayer``."""
    return run_node(ReplayerNode, 'replayer', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
