"""Executor tests of the follower node: hold on a stale leader, resume, reject bad broadcasts."""

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from formation_broadcast.follower_node import FollowerNode
from omni_robot.messages import make_odometry, pose_velocity_from_odometry

pytestmark = pytest.mark.ros


class Harness:
    def __init__(self, context, *overrides):
        self.follower = FollowerNode(context=context, parameter_overrides=[
            Parameter('name', value='f1'), Parameter('robots', value=['leader', 'f1']),
            Parameter('offset', value=[-1.0, 0.5, 0.0]), Parameter('leader_timeout', value=0.3),
            *overrides])
        self.peer = Node('peer', context=context)
        self.broadcast = self.peer.create_publisher(Odometry, '/formation/odom',
                                                    qos_profile_sensor_data)
        self.references = []
        self.peer.create_subscription(Odometry, '/f1/reference', self.references.append,
                                      qos_profile_sensor_data)
        self.leader_pose = (2.0, 1.0, math.pi / 2)
        self.leader_alive = True
        self.peer.create_timer(0.02, self._tick)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.follower)
        self.executor.add_node(self.peer)

    def send(self, name, pose, velocity=(0.0, 0.0, 0.0)):
        stamp = self.peer.get_clock().now().to_msg()
        self.broadcast.publish(make_odometry(stamp, name, pose, velocity))

    def _tick(self):
        if self.leader_alive:
            self.send('leader', self.leader_pose)
        self.send('f1', (0.0, 0.0, 0.0))

    def last_reference(self):
        return pose_velocity_from_odometry(self.references[-1])

    def close(self):
        self.executor.shutdown()
        self.follower.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    try:
        yield h
    finally:
        h.close()


def slot_is(harness, expected):
    if not harness.references:
        return False
    return np.allclose(harness.last_reference()[0], expected, atol=1e-6)


def test_reference_is_leader_pose_plus_rotated_offset(harness, spin):
    # Leader at (2, 1) heading +90 deg: the leader-frame offset (-1, 0.5) is (-0.5, -1) in world.
    assert spin(harness.executor, lambda: slot_is(harness, (1.5, 0.0, math.pi / 2)), 3.0)
    np.testing.assert_allclose(harness.last_reference()[1], 0.0)


def test_holds_on_a_stale_leader_and_resumes(harness, spin):
    assert spin(harness.executor, lambda: slot_is(harness, (1.5, 0.0, math.pi / 2)), 3.0)
    harness.leader_alive = False
    assert spin(harness.executor, lambda: slot_is(harness, (0.0, 0.0, 0.0)), 1.0)
    assert harness.follower.holding
    np.testing.assert_allclose(harness.last_reference()[1], 0.0)
    harness.leader_alive = True
    assert spin(harness.executor, lambda: slot_is(harness, (1.5, 0.0, math.pi / 2)), 1.0)
    assert not harness.follower.holding


def test_bad_and_unknown_broadcasts_are_rejected_and_counted(harness, spin):
    assert spin(harness.executor, lambda: len(harness.references) > 3, 3.0)
    harness.send('leader', (math.nan, 0.0, 0.0))
    harness.send('intruder', (9.0, 9.0, 0.0))
    assert spin(harness.executor, lambda: harness.follower.rejected['non_finite'] == 1 and
                harness.follower.rejected['unknown_robot'] == 1, 2.0)
    assert 'intruder' not in harness.follower.latest
    harness.executor.spin_once(timeout_sec=0.05)
    assert np.all(np.isfinite(harness.last_reference()[0]))


def send_stamped(harness, name, pose, stamp_s):
    msg = make_odometry(harness.peer.get_clock().now().to_msg(), name, pose, (0.0, 0.0, 0.0))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(stamp_s % 1 * 1e9)
    harness.broadcast.publish(msg)


def test_one_future_stamp_cannot_blind_the_follower(harness, spin):
    assert spin(harness.executor, lambda: slot_is(harness, (1.5, 0.0, math.pi / 2)), 3.0)
    now_s = harness.peer.get_clock().now().nanoseconds * 1e-9
    send_stamped(harness, 'leader', harness.leader_pose, now_s + 3600.0)
    assert spin(harness.executor, lambda: harness.follower.gate.rejected['future_stamp'] == 1,
                2.0)
    # Genuine broadcasts are still taken: the leader moves and the slot follows it.
    harness.leader_pose = (2.01, 1.0, math.pi / 2)
    assert spin(harness.executor, lambda: slot_is(harness, (1.51, 0.0, math.pi / 2)), 1.0)
    harness.leader_alive = False  # and a dead leader is still noticed
    assert spin(harness.executor, lambda: harness.follower.holding, 1.0)


def test_impossible_leader_poses_are_gated_and_do_not_hide_its_death(harness, spin):
    assert spin(harness.executor, lambda: slot_is(harness, (1.5, 0.0, math.pi / 2)), 3.0)
    for x in (70.0, -40.0, 12.0):
        harness.send('leader', (x, 5.0, 0.0))
    assert spin(harness.executor,
                lambda: harness.follower.gate.rejected['implausible_jump'] == 3, 2.0)
    assert slot_is(harness, (1.5, 0.0, math.pi / 2))
    harness.leader_alive = False
    rng = np.random.default_rng(7)
    forged = harness.peer.create_timer(0.007, lambda: harness.send(
        'leader', (*rng.uniform(-50.0, 50.0, 2), rng.uniform(-3.0, 3.0))))
    try:
        # Held within the leader timeout (0.3 s) plus a tick, as with a silent leader.
        started = harness.peer.get_clock().now()
        assert spin(harness.executor, lambda: harness.follower.holding, 1.0)
        held_after = (harness.peer.get_clock().now() - started).nanoseconds * 1e-9
        assert held_after < 0.3 + 0.1
        assert spin(harness.executor, lambda: slot_is(harness, (0.0, 0.0, 0.0)), 0.5)
    finally:
        harness.peer.destroy_timer(forged)
    status = dict((v.key, v.value) for v in harness.follower.diagnostics.statuses()[0].values)
    assert int(status['gated.implausible_jump']) + int(status.get('gated.acquiring', 0)) > 20


def test_runtime_parameter_changes_are_validated(harness, spin):
    follower = harness.follower
    result = follower.set_parameters([Parameter('offset', value=[1.0, math.inf, 0.0])])[0]
    assert not result.successful
    assert result.reason == 'offset dy must be a finite number, got inf'
    result = follower.set_parameters([Parameter('leader_name', value='f1')])[0]
    assert result.reason == "leader_name 'f1' must name another robot"
    result = follower.set_parameters([Parameter('leader_name', value='ghost')])[0]
    assert result.reason == "leader_name 'ghost' is not in robots ['leader', 'f1']"
    result = follower.set_parameters([Parameter('offset_frame', value='world')])[0]
    assert result.successful
    assert spin(harness.executor, lambda: slot_is(harness, (1.0, 1.5, math.pi / 2)), 2.0)


def test_reference_follows_each_leader_broadcast_not_the_timer(ros_context, spin):
    follower = FollowerNode(context=ros_context, parameter_overrides=[
        Parameter('name', value='f1'), Parameter('offset', value=[-1.0, 0.0, 0.0]),
        Parameter('rate_hz', value=0.2),  # the timer would publish every 5 s
        Parameter('gate_reacquire_count', value=1)])
    peer = Node('peer', context=ros_context)
    broadcast = peer.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
    references = []
    peer.create_subscription(Odometry, '/f1/reference', references.append,
                             qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(follower)
        executor.add_node(peer)
        for k in range(1, 6):
            broadcast.publish(make_odometry(peer.get_clock().now().to_msg(), 'leader',
                                            (0.01 * k, 0.0, 0.0), (0.0, 0.0, 0.0)))
            assert spin(executor, lambda: references and abs(
                references[-1].pose.pose.position.x - (0.01 * k - 1.0)) < 1e-9, 2.0)
    finally:
        executor.shutdown()
        follower.destroy_node()
        peer.destroy_node()
    assert len(references) >= 5



def test_only_the_broadcasts_it_uses_are_converted_and_garbage_is_counted(ros_context, spin):
    follower = FollowerNode(context=ros_context, parameter_overrides=[
        Parameter('name', value='f1'), Parameter('robots', value=['leader', 'f1', 'f2'])])
    peer = Node('peer', context=ros_context)
    broadcast = peer.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(follower)
        executor.add_node(peer)
        assert spin(executor, lambda: broadcast.get_subscription_count() > 0, 5.0)
        for k in range(3):
            broadcast.publish(make_odometry(peer.get_clock().now().to_msg(), 'f2',
                                            (0.01 * k, 0.0, 0.0), (0.0, 0.0, 0.0)))
        broadcast.publish(b'\x00\x01\x00\x00 not an odometry')  # raw bytes on the wire
        assert spin(executor, lambda: follower.unused_broadcasts == 3 and
                    follower.rejected['malformed'] == 1, 3.0)
        assert 'f2' not in follower.latest  # never converted nor gated
        assert sum(follower.gate.rejected.values()) == 0
    finally:
        executor.shutdown()
        follower.destroy_node()
        peer.destroy_node()


def test_start_with_trajectory_publishes_nothing_before_the_clocks_time_zero(ros_context, spin):
    # The latched clock names t = 0 0.4 s ahead: no reference before it (the robot stays at its
    # initial pose, as the leader does), the slot from the first tick at or after it.
    from std_msgs.msg import Header
    from rclpy.time import Time
    from formation_broadcast.leader_trajectory_node import LATCHED_QOS
    from formation_broadcast.scenario import TRAJECTORY_CLOCK_TOPIC
    h = Harness(ros_context, Parameter('start_with_trajectory', value=True))
    clock = h.peer.create_publisher(Header, TRAJECTORY_CLOCK_TOPIC, LATCHED_QOS)
    try:
        assert spin(h.executor, lambda: len(h.follower.latest) == 2, 3.0)
        spin(h.executor, lambda: False, 0.2)
        assert h.references == []  # no clock: waiting
        assert h.follower.health().message == 'waiting for the trajectory clock'
        zero_ns = h.peer.get_clock().now().nanoseconds + 400_000_000
        clock.publish(Header(stamp=Time(nanoseconds=zero_ns).to_msg()))
        assert spin(h.executor, lambda: h.follower.trajectory_origin_s is not None, 2.0)
        assert spin(h.executor, lambda: len(h.references) > 0, 2.0)
        first = h.references[0].header.stamp
        assert first.sec * 1_000_000_000 + first.nanosec >= zero_ns
        assert slot_is(h, (1.5, 0.0, math.pi / 2))
        assert h.follower.health().message == "following 'leader'"
    finally:
        h.close()
