"""ROS 2 node recording topics into a rosbag2-compatible MCAP bag.

``ros2 run formation_broadcast recorder --ros-args -p output:=DIR [-p topics:=[...]]
[-p exclude_regex:=...] [-p compression:=zstd]``

Discovers topics as they appear (every ``discovery_period`` s), subscribes to
each with raw (serialized) delivery and a QoS adapted to its publishers' offers
(as rosbag2 does), and writes every message with its receive time as
``log_time`` and its source time as ``publish_time``. Chunks are closed at
``max_chunk_age`` s at the latest, so a SIGKILL loses about that much.
SIGINT/SIGTERM close the bag properly. An unwritable ``output`` stops the node
with exit code 2 before it subscribes to anything.
"""

import importlib
import re
import sys

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from formation_broadcast.bag import BagWriter, qos_profile_dict
from omni_robot.diagnostics import OK, DiagnosticsReporter, Health
from omni_robot.node_runner import run_node
from omni_robot.ros_params import ParamSpec, declare_all

PARAMETERS = [
    ParamSpec('output', 'bag', 'Bag directory to create (must not exist or be empty)',
              read_only=True),
    ParamSpec('topics', [''], 'Topics to record ([""] = every topic)', read_only=True),
    ParamSpec('exclude_regex', '^/(rosout|parameter_events)$', 'Topics matching this are '
              'not recorded', read_only=True),
    ParamSpec('compression', 'none', "Chunk compression: 'none' or 'zstd'", read_only=True),
    ParamSpec('discovery_period', 0.5, 'Seconds between topic discoveries', (0.05, 60.0),
              read_only=True),
    ParamSpec('max_chunk_age', 1.0, 'A chunk is written to disk at most this old (s)',
              (0.05, 600.0), read_only=True),
    ParamSpec('expected_topics', [''], 'Topics subscribed at start, before discovery sees them, '
              "as 'topic pkg/msg/Type' (best-effort, so any publisher matches) or "
              "'topic pkg/msg/Type latched' (reliable, transient local)", read_only=True),
]


def message_class(type_name):
    """The Python class of ``pkg/msg/Type``."""
    package, namespace, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def _ns(duration):
    return duration.nanoseconds


def offered_profile(qos):
    """rosbag2's dictionary of one publisher's offered QoS (an rclpy QoSProfile)."""
    return qos_profile_dict(
        history=qos.history.name.lower(), depth=qos.depth,
        reliability=qos.reliability.name.lower(), durability=qos.durability.name.lower(),
        deadline_ns=_ns(qos.deadline), lifespan_ns=_ns(qos.lifespan),
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_ns=_ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def subscription_qos(profiles):
    """rosbag2's adapted request: reliable/transient-local only when every offer is."""
    reliable = profiles and all(p['reliability'] == 'reliable' for p in profiles)
    latched = profiles and all(p['durability'] == 'transient_local' for p in profiles)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def type_hash_text(endpoint):
    """``RIHS01_<hex>`` of an endpoint's type hash ('' when unknown)."""
    value = getattr(endpoint, 'topic_type_hash', None)
    if value is None:
        return ''
    if isinstance(value, str):
        return value
    version = value.get('version', 1) if isinstance(value, dict) else getattr(value, 'version', 1)
    digest = value.get('value') if isinstance(value, dict) else getattr(value, 'value', b'')
    if not digest or not any(digest):
        return ''
    return f'RIHS{version:02d}_' + bytes(digest).hex()


def expected_topics(entries):
    """``[(topic, type, latched)]`` from ``expected_topics`` entries ``'TOPIC TYPE [latched]'``.

    Raises
    ------
    ValueError
        Naming the entry that is not of that form.
    """
    result = []
    for entry in (e.split() for e in entries if e):
        if len(entry) not in (2, 3) or entry[2:] not in ([], ['latched']):
            raise ValueError(f"expected_topics entry {' '.join(entry)!r} is not "
                             "'TOPIC TYPE' or 'TOPIC TYPE latched'")
        result.append((entry[0], entry[1], entry[2:] == ['latched']))
    return result


class RecorderNode(Node):
    """Records discovered topics into a :class:`BagWriter`."""

    def __init__(self, node_name='recorder', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        # Relative names resolve in this node's namespace (a formation run with --namespace).
        self.topic_filter = [self.resolve_topic_name(t) for t in self.params['topics'] if t]
        try:
            self.exclude = re.compile(self.params['exclude_regex']) \
                if self.params['exclude_regex'] else None
        except re.error as error:
            raise ValueError(f'exclude_regex {self.params["exclude_regex"]!r}: {error}') from None
        expected = expected_topics(self.params['expected_topics'])
        self.subscriptions_ = {}
        self.types = {}
        # Everything that can refuse the configuration is checked above: the bag is opened
        # last, and closed (finalised) if anything after it fails.
        self.writer = BagWriter(self.params['output'], compression=self.params['compression'],
                                max_chunk_age_ns=int(self.params['max_chunk_age'] * 1e9))
        try:
            for topic, type_name, latched in expected:
                topic = self.resolve_topic_name(topic)
                if self.wanted(topic):
                    offer = {'reliability': 'reliable', 'durability': 'transient_local'}
                    self.subscribe(topic, type_name,
                                   subscription_qos([offer] if latched else []))
            self.create_timer(self.params['discovery_period'], self.discover)
            self.create_timer(self.params['max_chunk_age'] / 2.0, self.writer.flush)
            self.discover()
            self.diagnostics = DiagnosticsReporter(self, 'recorder', 'formation', self.health)
        except BaseException:
            self.writer.close()
            raise
        self.get_logger().info(f'recording into {self.writer.path}; ready')

    def wanted(self, topic):
        """Whether ``topic`` passes the topics list and the exclude regex, and lies in this
        node's namespace (another formation in the same domain is not recorded)."""
        if self.topic_filter and topic not in self.topic_filter:
            return False
        namespace = self.get_namespace().rstrip('/')
        if namespace and not topic.startswith(namespace + '/'):
            return False
        return not (self.exclude and self.exclude.search(topic))

    def discover(self):
        """Subscribe to every new wanted topic that has a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_ or not self.wanted(topic):
                continue
            if len(types) != 1:
                self.get_logger().warning(f'skipping {topic}: several types {types}',
                                          throttle_duration_sec=10.0)
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue
            self.subscribe(topic, types[0], subscription_qos(self.offers(topic)))

    def offers(self, topic):
        """The QoS profiles offered by the topic's current publishers."""
        return [offered_profile(p.qos_profile) for p in self.get_publishers_info_by_topic(topic)]

    def subscribe(self, topic, type_name, qos):
        """Subscribe (raw) to ``topic``; its channel is registered at the first message."""
        try:
            msg_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f'skipping {topic}: type {type_name} not installed',
                                      throttle_duration_sec=10.0)
            return
        self.types[topic] = type_name
        self.subscriptions_[topic] = self.create_subscription(
            msg_type, topic, lambda data, info, t=topic: self._on_message(t, data, info),
            qos or subscription_qos([]), raw=True)
        self.get_logger().info(f'recording {topic} [{type_name}]')

    def _register(self, topic):
        publishers = self.get_publishers_info_by_topic(topic)
        type_hash = type_hash_text(publishers[0]) if publishers else ''
        # Every Odometry of the project has its twist in child_frame_id (nav_msgs); the mark
        # tells readers of this bag from one recorded before, whose twists were world-frame.
        extra = {'twist_frame': 'body'} if self.types[topic] == 'nav_msgs/msg/Odometry' else None
        self.writer.add_topic(topic, self.types[topic],
                              [offered_profile(p.qos_profile) for p in publishers], type_hash,
                              extra_metadata=extra)
        self.get_logger().info(f'first message on {topic}')

    def _on_message(self, topic, data, info):
        if topic not in self.writer.topics:
            self._register(topic)
        received = info.get('received_timestamp') or self.get_clock().now().nanoseconds
        self.writer.write(topic, data, received, info.get('source_timestamp') or received)

    def health(self):
        """Topics and messages written so far."""
        return Health(OK, f'recording into {self.writer.path}',
                      {'topics': len(self.writer.counts),
                       'messages': sum(self.writer.counts.values())})

    def on_shutdown(self):
        """Close the bag (summary, metadata record, metadata.yaml)."""
        self.writer.close()
        total = sum(self.writer.counts.values())
        self.get_logger().info(f'closed {self.writer.path}: {total} messages on '
                               f'{len(self.writer.counts)} topics')


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast recorder``."""
    # The recorder needs each message's receive time: rclpy's (7.1) EventsExecutor fails on a
    # callback that takes the MessageInfo ("SystemError: null argument to internal routine").
    return run_node(RecorderNode, 'recorder', args, executor_kind='single',
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
