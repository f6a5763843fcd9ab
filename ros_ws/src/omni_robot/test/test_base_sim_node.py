"""The simulated base behind cmd_vel/odom, and the robot node driving it (base external)."""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from omni_robot.base_sim_node import BaseSimNode
from omni_robot.kinematics import body_to_world, compose_pose, wrap_angle
from omni_robot.messages import (make_body_twist_stamped, make_odometry,
                                 pose_velocity_from_odometry)
from omni_robot.robot_node import RobotNode

pytestmark = pytest.mark.ros

START = [0.5, -0.2, 0.3]


def spin_until(executor, condition, limit_s=5.0):
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline and not condition():
        executor.spin_once(timeout_sec=0.01)
    return condition()


def pose_of(msg, frame='world'):
    return pose_velocity_from_odometry(msg, frame_id=frame)[0]


class BaseHarness:
    """base_sim for robot 'b1' and a peer that sends cmd_vel and records what the base says."""

    def __init__(self, context, **parameters):
        overrides = [Parameter('name', value='b1'), Parameter('initial_pose', value=START)]
        overrides += [Parameter(k, value=v) for k, v in parameters.items()]
        self.base = BaseSimNode(context=context, parameter_overrides=overrides)
        self.peer = Node('test_peer', context=context)
        self.cmd_pub = self.peer.create_publisher(TwistStamped, '/b1/cmd_vel', 10)
        self.odom, self.truth, self.wheels = [], [], []
        self.peer.create_subscription(Odometry, '/b1/odom', self.odom.append,
                                      qos_profile_sensor_data)
        self.peer.create_subscription(Odometry, '/b1/ground_truth', self.truth.append,
                                      qos_profile_sensor_data)
        self.peer.create_subscription(JointState, '/b1/wheel_speeds', self.wheels.append,
                                      qos_profile_sensor_data)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.base)
        self.executor.add_node(self.peer)

    def send(self, body_velocity, frame='b1/base_link', age_s=0.0):
        stamp = self.peer.get_clock().now().nanoseconds - int(age_s * 1e9)
        msg = make_body_twist_stamped(self.peer.get_clock().now().to_msg(), frame,
                                      body_velocity)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        self.cmd_pub.publish(msg)

    def close(self):
        self.executor.shutdown()
        self.base.destroy_node()
        self.peer.destroy_node()


def test_ground_truth_is_the_body_frame_commands_integrated(ros_context):
    harness = BaseHarness(ros_context)
    commands = {}
    harness.peer.create_subscription(
        TwistStamped, '/b1/cmd_vel',
        lambda m: commands.__setitem__(len(commands), np.array(
            [m.twist.linear.x, m.twist.linear.y, m.twist.angular.z])), 10)
    try:
        velocity = np.array([0.3, 0.1, 0.4])
        harness.peer.create_timer(0.02, lambda: harness.send(velocity))
        assert spin_until(harness.executor, lambda: len(harness.truth) >= 60)
        # From the first tick that moved, integrate the command the base held through the
        # nominal kinematics: pose += dt R(theta) v_body (the plant's Euler step).
        stamps = 1e-9 * np.diff([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                                 for m in harness.truth], prepend=0)
        poses = np.array([pose_of(m) for m in harness.truth])
        moving = int(np.argmax(np.any(np.abs(poses - START) > 1e-12, axis=1)))
        pose = poses[moving].copy()
        for k in range(moving + 1, len(poses)):
            pose = pose + stamps[k] * body_to_world(pose[2], velocity)
            pose[2] = wrap_angle(pose[2])
        np.testing.assert_allclose(pose, poses[-1], atol=1e-9)
        # odom: the same pose in the frame the base started in, the encoders' body twist.
        odom = harness.odom[-1]
        assert (odom.header.frame_id, odom.child_frame_id) == ('b1/odom', 'b1/base_link')
        np.testing.assert_allclose(compose_pose(START, pose_of(odom, 'b1/odom')), poses[-1],
                                   atol=1e-9)
        t = odom.twist.twist
        np.testing.assert_allclose([t.linear.x, t.linear.y, t.angular.z], velocity, atol=1e-9)
        assert commands
    finally:
        harness.close()


def test_a_stale_command_brakes_within_the_timeout_and_one_tick(ros_context):
    harness = BaseHarness(ros_context, cmd_vel_timeout=0.2)
    try:
        harness.send([0.5, 0.0, 0.0])
        assert spin_until(harness.executor, lambda: harness.wheels and
                          np.any(np.abs(harness.wheels[-1].velocity) > 1.0))
        sent = harness.base.command[1]
        assert spin_until(harness.executor, lambda: not np.any(harness.wheels[-1].velocity))
        stopped = harness.wheels[-1].header.stamp
        braked_after = stopped.sec + 1e-9 * stopped.nanosec - sent
        assert 0.2 < braked_after <= 0.2 + 0.02 + 0.005
        assert harness.base.braking_ticks > 0
    finally:
        harness.close()


def test_bad_commands_are_rejected_and_counted_and_never_applied(ros_context):
    harness = BaseHarness(ros_context)
    try:
        harness.send([math.nan, 0.0, 0.0])
        harness.send([0.5, 0.0, 0.0], frame='b2/base_link')
        harness.send([0.5, 0.0, 0.0], age_s=1.0)
        assert spin_until(harness.executor, lambda: sum(harness.base.rejected.values()) == 3)
        assert dict(harness.base.rejected) == {'non_finite': 1, 'wrong_frame': 1, 'stale': 1}
        assert harness.base.command is None
        assert spin_until(harness.executor, lambda: len(harness.truth) >= 5)
        np.testing.assert_allclose(pose_of(harness.truth[-1]), START, atol=1e-12)
    finally:
        harness.close()


def test_robot_with_an_external_base_moves_as_the_simulated_robot(ros_context):
    """b1 drives base_sim by cmd_vel/odom, b2 simulates itself; same start, same target."""
    base = BaseSimNode(context=ros_context, parameter_overrides=[
        Parameter('name', value='b1'), Parameter('initial_pose', value=START)])
    nodes = [base] + [RobotNode(node_name=name, context=ros_context, parameter_overrides=[
        Parameter('name', value=name), Parameter('initial_pose', value=START),
        Parameter('base', value=kind)]) for name, kind in (('b1', 'external'), ('b2', 'sim'))]
    peer = Node('test_peer', context=ros_context)
    target = np.array([1.0, 0.2, 0.0])
    truth = {'b1': [], 'b2': []}
    for name in truth:
        publisher = peer.create_publisher(Odometry, f'/{name}/reference', qos_profile_sensor_data)
        peer.create_timer(0.02, lambda p=publisher, n=name: p.publish(make_odometry(
            peer.get_clock().now().to_msg(), n, target, (0, 0, 0))))
        peer.create_subscription(Odometry, f'/{name}/ground_truth', truth[name].append,
                                 qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        for node in nodes + [peer]:
            executor.add_node(node)
        spin_until(executor, lambda: False, limit_s=3.0)
        external, simulated = nodes[1], nodes[2]
        assert not external.was_holding and external.ticks > 120
        errors = {name: np.hypot(*(pose_of(msgs[-1])[:2] - target[:2]))
                  for name, msgs in truth.items()}
        assert errors['b1'] < 1.5 * errors['b2'] + 1e-3 and errors['b1'] < 0.02
        assert external.rejected == {} and base.rejected == {}
    finally:
        executor.shutdown()
        for node in nodes + [peer]:
            node.destroy_node()


def test_an_unknown_base_is_refused_naming_the_parameter(ros_context):
    with pytest.raises(ValueError, match="parameter 'base' must be one of sim, external, got "
                                         "'gazebo'"):
        RobotNode(context=ros_context, parameter_overrides=[
            Parameter('name', value='b1'), Parameter('base', value='gazebo')])


def test_bad_odom_is_rejected_and_counted_and_never_fused(ros_context):
    robot = RobotNode(context=ros_context, parameter_overrides=[
        Parameter('name', value='b1'), Parameter('initial_pose', value=START),
        Parameter('base', value='external')])
    peer = Node('test_peer', context=ros_context)
    odom_pub = peer.create_publisher(Odometry, '/b1/odom', 10)
    executor = SingleThreadedExecutor(context=ros_context)

    def odom(pose, frame='b1/odom', child='b1/base_link', stamp_ns=None):
        msg = make_odometry(peer.get_clock().now().to_msg(), child, pose, (0, 0, 0),
                            frame_id=frame)
        if stamp_ns is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        odom_pub.publish(msg)
    try:
        executor.add_node(robot)
        executor.add_node(peer)
        now_ns = peer.get_clock().now().nanoseconds
        odom([0.0, 0.0, 0.0], stamp_ns=now_ns)
        assert spin_until(executor, lambda: robot.core is not None)
        # The odom frame's origin is the initial pose.
        np.testing.assert_allclose(robot.core.filter.state, START, atol=1e-12)
        odom([math.nan, 0.0, 0.0])
        odom([0.1, 0.0, 0.0], frame='world')
        odom([0.1, 0.0, 0.0], child='b2/base_link')
        odom([0.1, 0.0, 0.0], stamp_ns=now_ns - 1_000_000)
        assert spin_until(executor, lambda: sum(robot.rejected.values()) == 4)
        assert dict(robot.rejected) == {'non_finite': 1, 'wrong_frame': 2, 'out_of_order': 1}
        assert robot.ticks == 1
        np.testing.assert_allclose(robot.core.filter.state, START, atol=1e-12)
    finally:
        executor.shutdown()
        robot.destroy_node()
        peer.destroy_node()
