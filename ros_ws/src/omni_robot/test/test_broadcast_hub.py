"""The shared broadcast subscription: one per context and topic in a container, the messages
each consumer wants decoded once, garbage counted by every consumer, the container's own
broadcasts read in process and their DDS copies dropped; the same for any raw subscription
(the monitor's ground truth)."""

import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message

from omni_robot.broadcast_hub import COPIES_KEPT_PER_ROBOT, broadcast_hub
from omni_robot.messages import make_odometry, validated_odometry
from omni_robot.sharing import (CopyFilter, InProcessPublisher, in_process, in_process_held,
                                RawSubscription, read_in_process)

pytestmark = pytest.mark.ros


class Consumer:
    """Wants the robots in ``names``; keeps what it gets."""

    def __init__(self, names, fail=False, events=None):
        self.names, self.fail, self.events = names, fail, events
        self.messages, self.rejected, self.skipped = [], [], 0

    def wants_broadcast(self, name):
        self.skipped += name not in self.names
        return name in self.names

    def on_broadcast(self, msg):
        self.messages.append(msg)
        if self.events is not None:
            self.events.append(f'read {msg.child_frame_id}')
        if self.fail:
            raise RuntimeError('a consumer bug')

    def on_broadcast_rejected(self, reason):
        self.rejected.append(reason)


def publish_three_and_garbage(context, nodes, consumers, spin):
    """Broadcasts of robots a, b, c and one malformed message, spun until delivered."""
    peer = Node('peer', context=context)
    publisher = peer.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=context)
    try:
        for node in (*nodes, peer):
            executor.add_node(node)
        assert spin(executor, lambda: publisher.get_subscription_count() > 0, 5.0)
        for name in ('a', 'b', 'c'):
            publisher.publish(make_odometry(peer.get_clock().now().to_msg(), name,
                                            (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        publisher.publish(b'\x00\x01\x00\x00 not an odometry')
        spin(executor, lambda: all(c.rejected for c in consumers), 3.0)
        return publisher.get_subscription_count()
    finally:
        executor.shutdown()
        peer.destroy_node()


def test_a_container_shares_one_subscription_and_decodes_once(ros_context, spin, sharing):
    nodes = [Node(f'n{k}', context=ros_context) for k in range(2)]
    only_a, a_and_b = Consumer({'a'}), Consumer({'a', 'b'})
    try:
        hubs = [broadcast_hub(nodes[0], only_a, 3), broadcast_hub(nodes[1], a_and_b, 3)]
        subscribers = publish_three_and_garbage(ros_context, nodes, [only_a, a_and_b], spin)
    finally:
        for node in nodes:
            node.destroy_node()
    assert hubs[0] is hubs[1] and subscribers == 1 and hubs[0].taken == 4
    assert [m.child_frame_id for m in only_a.messages] == ['a']
    assert [m.child_frame_id for m in a_and_b.messages] == ['a', 'b']
    assert only_a.messages[0] is a_and_b.messages[0]  # decoded once for both
    assert (only_a.skipped, a_and_b.skipped) == (2, 1)
    assert only_a.rejected == a_and_b.rejected == ['malformed']


def test_without_sharing_each_node_has_its_own_subscription(ros_context, spin):
    nodes = [Node(f'n{k}', context=ros_context) for k in range(2)]
    consumers = [Consumer({'a'}), Consumer({'a'})]
    try:
        hubs = [broadcast_hub(node, c, 3) for node, c in zip(nodes, consumers)]
        subscribers = publish_three_and_garbage(ros_context, nodes, consumers, spin)
    finally:
        for node in nodes:
            node.destroy_node()
    assert hubs[0] is not hubs[1] and subscribers == 2
    assert consumers[0].messages[0] is not consumers[1].messages[0]
    assert all(c.rejected == ['malformed'] for c in consumers)


def test_a_raising_consumer_does_not_keep_the_message_from_the_others(ros_context, sharing):
    node = Node('n', context=ros_context)
    failing, other = Consumer({'a'}, fail=True), Consumer({'a'})
    try:
        hub = broadcast_hub(node, failing, 3)
        broadcast_hub(node, other, 3)
        data = serialize_message(make_odometry(node.get_clock().now().to_msg(), 'a',
                                               (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        with pytest.raises(RuntimeError, match='a consumer bug'):
            hub.reader.on_dds_bytes(data)
    finally:
        node.destroy_node()
    assert len(failing.messages) == len(other.messages) == 1


def test_namespaces_get_hubs_of_their_own(ros_context, sharing):
    # Each reads in process only what its own namespace's robots publish.
    nodes = [Node('n', namespace=ns, context=ros_context) for ns in ('/team_a', '/team_b')]
    consumers = [Consumer({'a'}), Consumer({'a'})]
    try:
        hubs = [broadcast_hub(node, c, 3) for node, c in zip(nodes, consumers)]
        publisher = in_process(nodes[0], nodes[0].create_publisher(
            Odometry, 'formation/odom', qos_profile_sensor_data))
        publisher.publish(odometry_bytes(nodes[0], 'a'))
    finally:
        for node in nodes:
            node.destroy_node()
    assert [h.topic for h in hubs] == ['/team_a/formation/odom', '/team_b/formation/odom']
    assert [h.read_in_process for h in hubs] == [1, 0]
    assert [len(c.messages) for c in consumers] == [1, 0]


def test_a_broadcast_is_validated_once_for_every_consumer(ros_context, sharing, monkeypatch):
    import numpy as np
    from omni_robot import broadcast_hub as hub_module
    from omni_robot.messages import MessageRejected, odometry_from_cdr
    calls = []
    monkeypatch.setattr(hub_module, 'validated_odometry',
                        lambda msg: calls.append(msg) or validated_odometry(msg))
    node = Node('n', context=ros_context)
    try:
        hub = broadcast_hub(node, Consumer({'a'}), 3)
        stamp = node.get_clock().now().to_msg()
        msg = odometry_from_cdr(serialize_message(make_odometry(
            stamp, 'a', (1.0, 2.0, 0.5), (0.3, 0.0, 0.1), covariance=np.diag([0.04, 0.01, 0.0]))))
        first, second = hub.validated(msg), hub.validated(msg)
        bad = odometry_from_cdr(serialize_message(make_odometry(
            stamp, 'a', (float('nan'), 0.0, 0.0), (0.0, 0.0, 0.0))))
        reasons = []
        for _ in range(2):
            with pytest.raises(MessageRejected) as error:
                hub.validated(bad)
            reasons.append(error.value.reason)
    finally:
        node.destroy_node()
    assert calls == [msg, bad]
    expected_pose, expected_velocity, expected_sigma = validated_odometry(msg)
    for pose, velocity, sigma in (first, second):
        np.testing.assert_array_equal(pose, expected_pose)
        np.testing.assert_array_equal(velocity, expected_velocity)
        assert sigma == expected_sigma == 0.2
    assert first[0] is not second[0] and first[1] is not second[1]  # arrays of their own
    assert reasons == ['non_finite', 'non_finite']


def odometry_bytes(node, name, x=0.0):
    return serialize_message(make_odometry(node.get_clock().now().to_msg(), name,
                                           (x, 0.0, 0.0), (0.0, 0.0, 0.0)))


@pytest.mark.parametrize('outside_reader', [False, True])
def test_a_container_reads_its_own_broadcasts_in_process_and_drops_their_copies(
        ros_context, spin, sharing, outside_reader):
    # In a container the consumers get a broadcast within its publish. It goes out over DDS
    # only while someone else subscribes (here a plain subscription standing for another
    # process), and then its copy is taken and dropped. A message from elsewhere, or the same
    # sender's other bytes, is read as ever.
    node, peer = Node('n', context=ros_context), Node('peer', context=ros_context)
    consumer, outside = Consumer({'a'}), []
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        hub = broadcast_hub(node, consumer, 3)
        local = in_process(node, node.create_publisher(Odometry, '/formation/odom',
                                                       qos_profile_sensor_data))
        remote = peer.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
        if outside_reader:
            peer.create_subscription(Odometry, '/formation/odom', outside.append,
                                     qos_profile_sensor_data, raw=True)
        for spinning in (node, peer):
            executor.add_node(spinning)
        readers = 1 + outside_reader
        assert spin(executor, lambda: local.publisher.get_subscription_count() == readers, 5.0)
        local.publish(odometry_bytes(node, 'a', 1.0))
        read_at_publish = [m.child_frame_id for m in consumer.messages]
        remote.publish(odometry_bytes(peer, 'a', 2.0))  # the same sender's name, other bytes
        assert spin(executor, lambda: hub.taken == 1 + outside_reader
                    and len(outside) == 2 * outside_reader, 5.0)
    finally:
        executor.shutdown()
        node.destroy_node()
        peer.destroy_node()
    assert read_at_publish == ['a']
    assert (hub.read_in_process, hub.in_process_copies) == (1, int(outside_reader))
    assert [m.pose.pose.position.x for m in consumer.messages] == [1.0, 2.0]


def test_a_hub_keeps_four_broadcasts_a_robot_to_recognise_their_copies(ros_context, sharing):
    node = Node('n', context=ros_context)
    consumer = Consumer({'a'})
    try:
        hub = broadcast_hub(node, consumer, 2)
        published = [odometry_bytes(node, 'a', float(k)) for k in range(9)]
        for data in published:
            hub.reader.on_in_process_bytes(data)
        for data in published:  # the copies, late: the first one is forgotten
            hub.reader.on_dds_bytes(data)
    finally:
        node.destroy_node()
    assert COPIES_KEPT_PER_ROBOT * 2 == 8
    assert hub.in_process_copies == 8
    assert [m.pose.pose.position.x for m in consumer.messages] == [*map(float, range(9)), 0.0]


def test_without_sharing_a_publisher_is_left_as_it_is(ros_context):
    node = Node('n', context=ros_context)
    try:
        publisher = node.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
        assert in_process(node, publisher) is publisher
        hub = broadcast_hub(node, Consumer({'a'}), 3)
        publisher.publish(odometry_bytes(node, 'a'))
    finally:
        node.destroy_node()
    assert hub.read_in_process == 0


def test_robots_of_a_container_hand_their_broadcasts_to_its_readers_within_the_tick(
        ros_context, sharing):
    # The batch's broadcasts are read after all its robots have published, the leader's (it
    # ticks after the batch) within its publish; a reader that raises does not cost a robot
    # its other messages of the tick.
    from rclpy.parameter import Parameter
    from omni_robot.robot_node import RobotNode
    robots = [RobotNode(context=ros_context, parameter_overrides=[
        Parameter('name', value=name), Parameter('tick_last', value=name == 'leader')])
        for name in ('r1', 'r2', 'leader')]
    events = []
    fine = Consumer({'r1', 'r2', 'leader'}, events=events)
    failing = Consumer({'r2'}, fail=True, events=events)
    try:
        hub = broadcast_hub(robots[0], fine, 3)
        broadcast_hub(robots[1], failing, 3)
        for robot in robots:
            robot.cmd_pub = RecordingPublisher(f'{robot.robot_name} cmd', events)
            robot.truth_pub = RecordingPublisher(f'{robot.robot_name} truth', events)
        with pytest.raises(RuntimeError, match='a consumer bug'):
            robots[0].timer.callback()
    finally:
        for robot in robots:
            robot.destroy_node()
    assert events == ['r1 cmd', 'r1 truth', 'r2 cmd', 'r2 truth', 'read r1', 'read r2',
                      'read r2', 'read leader', 'leader cmd', 'leader truth']
    assert hub.read_in_process == 3
    assert [robot.published for robot in robots] == [1, 1, 1]


class RecordingPublisher:
    """Stands for a publisher: notes ``label`` for each message."""

    def __init__(self, label, events):
        self.label, self.events = label, events

    def publish(self, _data):
        self.events.append(self.label)


def test_held_reads_are_made_in_order_on_leaving_and_the_first_failure_raised(sharing):
    calls = []

    def reader(data):
        calls.append(data)
        if data == b'bad':
            raise RuntimeError('a reader bug')

    class Publisher:
        topic_name = '/t'

        def publish(self, data):
            calls.append(b'sent ' + data)

        def get_subscription_count(self):
            return 2  # the reader's and one elsewhere

    class Context:
        pass

    context = Context()
    read_in_process(context, '/t', reader)
    publisher = InProcessPublisher(Publisher(), context)
    with pytest.raises(ValueError, match='the block'):
        with in_process_held():
            for data in (b'one', b'bad', b'two'):
                publisher.publish(data)
            assert calls == [b'sent one', b'sent bad', b'sent two']
            raise ValueError('the block')
    assert calls[3:] == [b'one', b'bad', b'two']
    with pytest.raises(RuntimeError, match='a reader bug'):
        with in_process_held():
            publisher.publish(b'bad')
            publisher.publish(b'three')
    assert calls[-2:] == [b'bad', b'three']
    publisher.publish(b'four')  # not held: read within the publish
    assert calls[-2:] == [b'sent four', b'four']


def test_a_raw_subscription_reads_in_process_and_drops_the_copies(ros_context, spin, sharing):
    # The monitor's ground truth in a container: read within the robot's publish; over DDS
    # only while someone else subscribes, and then the copy is dropped.
    node, peer = Node('n', context=ros_context), Node('peer', context=ros_context)
    read, outside = [], []
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        subscription = RawSubscription(node, Odometry, '/r1/ground_truth', read.append,
                                        qos_profile_sensor_data, kept=8)
        publisher = in_process(node, node.create_publisher(Odometry, '/r1/ground_truth',
                                                           qos_profile_sensor_data))
        executor.add_node(node)
        executor.add_node(peer)
        assert spin(executor, lambda: publisher.publisher.get_subscription_count() == 1, 5.0)
        alone = odometry_bytes(node, 'r1', 1.0)
        publisher.publish(alone)  # only the in-process reader: not sent over DDS
        assert read == [alone]
        peer.create_subscription(Odometry, '/r1/ground_truth', outside.append,
                                 qos_profile_sensor_data, raw=True)
        assert spin(executor, lambda: publisher.publisher.get_subscription_count() == 2, 5.0)
        watched = odometry_bytes(node, 'r1', 2.0)
        publisher.publish(watched)
        assert read == [alone, watched]
        assert spin(executor, lambda: outside == [watched], 5.0)
        spin(executor, lambda: len(read) > 2, 0.5)  # the local copy comes too: dropped
        topic = subscription.topic_name
    finally:
        executor.shutdown()
        node.destroy_node()
        peer.destroy_node()
    assert topic == '/r1/ground_truth'
    assert read == [alone, watched]


def test_a_copy_filter_forgets_the_oldest_beyond_what_it_keeps():
    copies = CopyFilter(kept=2)
    for data in (b'one', b'two', b'three'):
        copies.read(data)
    assert [copies.is_copy(d) for d in (b'one', b'two', b'three', b'three')] == \
        [False, True, True, False]
    assert copies.copies == 2


def test_without_sharing_a_raw_subscription_is_a_plain_one(ros_context):
    node = Node('n', context=ros_context)
    read = []
    try:
        RawSubscription(node, Odometry, '/r1/ground_truth', read.append,
                         qos_profile_sensor_data, kept=8)
        publisher = in_process(node, node.create_publisher(Odometry, '/r1/ground_truth',
                                                           qos_profile_sensor_data))
        publisher.publish(odometry_bytes(node, 'r1'))
    finally:
        node.destroy_node()
    assert read == []  # only through DDS, when spun
