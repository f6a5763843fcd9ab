"""Executor test of the trajectory node under simulated time."""

import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

pytestmark = pytest.mark.ros


def test_trajectory_under_a_sim_clock_that_started_after_its_time_offset(ros_context, spin):
    # /clock at 5 s with time_offset 10 s: trajectory time 0 falls before the clock's zero.
    # It used to raise ValueError (a negative Time); now it publishes, without the clock.
    from rosgraph_msgs.msg import Clock
    from formation_broadcast.leader_trajectory_node import LeaderTrajectoryNode
    trajectory = LeaderTrajectoryNode(context=ros_context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('time_offset', value=10.0),
        Parameter('wait_for_subscribers', value=0)])
    peer = Node('peer', context=ros_context)
    clock = peer.create_publisher(Clock, '/clock', 10)
    references = []
    peer.create_subscription(Odometry, '/leader/reference', references.append,
                             qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(trajectory)
        executor.add_node(peer)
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
    finally:
        executor.shutdown()
        trajectory.destroy_node()
        peer.destroy_node()
