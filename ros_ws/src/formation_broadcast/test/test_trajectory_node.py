"""Executor test of the trajectory node under simulated time."""

from contextlib import contextmanager

import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

pytestmark = pytest.mark.ros


@contextmanager
def listening(ros_context, trajectory):
    """``(executor, peer, references)``: ``trajectory`` and a peer node recording
    ``/leader/reference`` on one executor, both destroyed on leaving."""
    peer = Node('peer', context=ros_context)
    references = []
    peer.create_subscription(Odometry, '/leader/reference', references.append,
                             qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(trajectory)
        executor.add_node(peer)
        yield executor, peer, references
    finally:
        executor.shutdown()
        trajectory.destroy_node()
        peer.destroy_node()


def test_trajectory_under_a_sim_clock_that_started_after_its_time_offset(ros_context, spin):
    # /clock at 5 s with time_offset 10 s: trajectory time 0 falls before the clock's zero.
    # It used to raise ValueError (a negative Time); now it publishes, without the clock.
    from rosgraph_msgs.msg import Clock
    from formation_broadcast.leader_trajectory_node import LeaderTrajectoryNode
    trajectory = LeaderTrajectoryNode(context=ros_context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('time_offset', value=10.0),
        Parameter('wait_for_subscribers', value=0)])
    with listening(ros_context, trajectory) as (executor, peer, references):
        clock = peer.create_publisher(Clock, '/clock', 10)
        spin(executor, lambda: False, 0.3)
        assert references == []  # no /clock yet: nothing published

        sim_ns = [5_000_000_000]

        def tick():  # a simulated clock from 5 s on, 10 ms per tick
            sim_ns[0] += 10_000_000
            now = Clock()
            now.clock.sec, now.clock.nanosec = divmod(sim_ns[0], 1_000_000_000)
            clock.publish(now)
        peer.create_timer(0.01, tick)
        assert spin(executor, lambda: len(references) > 3, 3.0)
        assert 5 <= references[-1].header.stamp.sec < 10


def test_the_clock_waits_for_its_subscribers_and_time_zero_falls_start_delay_later(ros_context,
                                                                                   spin):
    from std_msgs.msg import Header
    from formation_broadcast.leader_trajectory_node import LATCHED_QOS, LeaderTrajectoryNode
    from formation_broadcast.scenario import TRAJECTORY_CLOCK_TOPIC
    trajectory = LeaderTrajectoryNode(context=ros_context, parameter_overrides=[
        Parameter('wait_for_subscribers', value=1), Parameter('wait_for_clock_subscribers',
                                                              value=1),
        Parameter('start_delay', value=1.0)])
    clocks = []
    with listening(ros_context, trajectory) as (executor, peer, references):
        spin(executor, lambda: False, 0.3)
        assert trajectory.origin is None  # the reference's subscriber only: waiting
        assert trajectory.health().message == 'waiting for subscribers before starting the clock'
        peer.create_subscription(Header, TRAJECTORY_CLOCK_TOPIC, clocks.append, LATCHED_QOS)
        assert spin(executor, lambda: clocks, 3.0)
        started_s = peer.get_clock().now().nanoseconds * 1e-9
        zero_s = clocks[0].stamp.sec + clocks[0].stamp.nanosec * 1e-9
        # A float of seconds since 1970 resolves 0.24 us: 1e-9 failed by one rounding step.
        assert zero_s == pytest.approx(trajectory.origin, abs=1e-6)
        assert 0.5 < zero_s - started_s <= 1.0  # t = 0 is start_delay after the first tick
        assert references == [] and trajectory.health().message == 'starting after start_delay'
        assert spin(executor, lambda: references, 2.0)
        first = references[0].header.stamp
        assert first.sec + first.nanosec * 1e-9 >= zero_s
        assert trajectory.health().message == 'publishing'
