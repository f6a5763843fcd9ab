"""ROS 2 node republishing a bag with its original timing.

``ros2 run formation_broadcast replayer --ros-args -p bag:=DIR [-p rate:=1.0] [-p loop:=false]
[-p topics:=[...]] [-p start_offset:=0.0] [-p clock:=false]``

Messages go out in log-time order, each when ``(log_time - start) / rate`` has
elapsed, on publishers whose QoS is the first recorded
offer of the topic. ``clock:=true`` also publishes ``/clock`` with the bag time.
The bag is streamed (read as it plays, its memory does not grow with the bag) and paced on
a steady clock, so ``use_sim_time:=true`` works with its own ``/clock``. At the end of the
bag it starts again with ``loop``, else ``done`` turns true and, as ``ros2 bag play``, the
process exits 0.
"""

from collections import Counter
import sys

import yaml
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from formation_broadcast.bag import BagError, read_channels, read_messages, read_time_range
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
    """Plays a bag back onto the graph, streaming it (memory does not grow with the bag)."""

    def __init__(self, node_name='replayer', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        if not self.params['bag']:
            raise BagError('parameter bag is required (a bag directory or .mcap file)')
        self.wanted = [t for t in self.params['topics'] if t] or None
        self.publishers_ = {}
        self.skipped = Counter()
        for topic, (type_name, metadata) in read_channels(self.params['bag']).items():
            if self.wanted is None or topic in self.wanted:
                try:
                    message_type = message_class(type_name)
                except (ImportError, AttributeError, ValueError):
                    self.get_logger().warning(f'not playing {topic}: unknown type {type_name!r}')
                    continue
                self.publishers_[topic] = self.create_publisher(
                    message_type, topic, recorded_qos(metadata))
        span = read_time_range(self.params['bag'])
        if span is None or not self.publishers_:
            raise BagError(f'{self.params["bag"]}: no messages to play')
        self.bag_start = span[0] + int(self.params['start_offset'] * 1e9)
        self.clock_pub = self.create_publisher(Clock, '/clock', 10) \
            if self.params['clock'] else None
        # Paced on a steady clock: with use_sim_time the node's clock follows the /clock this
        # node publishes itself, and would wait for it for ever.
        self.steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self.published = 0
        self.loops = 0
        self.done = False
        self.finished = False  # read by run_node: the process exits 0 at the end
        self.stream = None
        self.rewind()
        self.create_timer(self.params['tick_period'], self._on_tick, clock=self.steady)
        self.get_logger().info(f'playing {self.params["bag"]} on {len(self.publishers_)} topics '
                               f'at rate {self.params["rate"]:g}'
                               + (', looping' if self.params['loop'] else ''))

    def _messages(self):
        """The bag's messages to play, in log-time order, read as they are needed."""
        for message in read_messages(self.params['bag'], self.wanted):
            if message[0] not in self.publishers_:
                self.skipped[(message[0], 'unknown_type')] += 1
            elif message[2] >= self.bag_start:
                yield message

    def rewind(self):
        """Start again from the bag's start (plus ``start_offset``)."""
        if self.stream is not None:
            self.stream.close()
        self.stream = self._messages()
        self.pending = next(self.stream, None)
        self.started_ns = None

    def _on_tick(self):
        if self.done:
            return
        now = self.steady.now().nanoseconds
        if self.started_ns is None:
            self.started_ns = now
        bag_time = self.bag_start + int((now - self.started_ns) * self.params['rate'])
        while self.pending is not None and self.pending[2] <= bag_time:
            topic, _, _, _, data = self.pending
            self.publishers_[topic].publish(data)
            self.published += 1
            self.pending = next(self.stream, None)
        if self.clock_pub is not None:
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(bag_time, 1_000_000_000)
            self.clock_pub.publish(clock)
        if self.pending is None:
            if self.params['loop']:
                self.loops += 1
                self.get_logger().info(f'end of the bag: loop {self.loops}')
                self.rewind()
            else:
                self.done = self.finished = True
                self.get_logger().info(f'played {self.published} messages; done'
                                       + (f' (skipped {dict(self.skipped)})'
                                          if self.skipped else ''))


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast replayer``."""
    return run_node(ReplayerNode, 'replayer', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
