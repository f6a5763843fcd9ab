"""Executor test of the fault relay: seeded drops, every relayed message late by the delay."""

import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from formation_broadcast.fault_relay_node import FaultRelayNode
from formation_broadcast.scenario import SENT_TOPIC
from omni_robot.messages import make_odometry, stamp_to_seconds

pytestmark = pytest.mark.ros


def test_relay_drops_and_delays_the_broadcast(ros_context, spin):
    relay = FaultRelayNode(context=ros_context, parameter_overrides=[
        Parameter('drop', value=0.3), Parameter('delay', value=0.05),
        Parameter('seed', value=4)])
    peer = Node('peer', context=ros_context)
    sent = peer.create_publisher(Odometry, SENT_TOPIC, qos_profile_sensor_data)
    received = []
    peer.create_subscription(
        Odometry, '/formation/odom',
        lambda m: received.append((peer.get_clock().now().nanoseconds * 1e-9, m)),
        qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(relay)
        executor.add_node(peer)
        assert spin(executor, lambda: sent.get_subscription_count() > 0 and
                    relay.publisher.get_subscription_count() > 0, 5.0)
        for k in range(100):
            sent.publish(make_odometry(peer.get_clock().now().to_msg(), 'leader',
                                       (0.01 * k, 0.0, 0.0), (0.0, 0.0, 0.0)))
            spin(executor, lambda: False, 0.01)
        assert spin(executor, lambda: relay.link.offered == 100 and relay.link.queued == 0 and
                    len(received) == relay.link.delivered, 3.0)
    finally:
        executor.shutdown()
        relay.destroy_node()
        peer.destroy_node()
    assert 15 <= relay.link.dropped <= 45  # 30 of 100 expected; binomial sigma 4.6
    xs = [m.pose.pose.position.x for _, m in received]
    assert xs == sorted(xs) and len(set(xs)) == len(xs)  # FIFO, no duplicates
    ages = [t - stamp_to_seconds(m.header.stamp) for t, m in received]
    assert min(ages) >= 0.05
