"""Three robots, the leader trajectory, two followers and the monitor in one executor."""

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from formation_broadcast.follower_node import FollowerNode
from formation_broadcast.leader_trajectory_node import LeaderTrajectoryNode
from formation_broadcast.monitor_node import MonitorNode
from omni_robot.robot_node import RobotNode

pytestmark = [pytest.mark.ros, pytest.mark.slow]

START = {'leader': [1.25, -0.5, 0.0], 'follower_1': [0.3, 0.2, 0.0],
         'follower_2': [1.0, -1.6, 0.0]}
OFFSETS = {'follower_1': [-1.0, 0.6, 0.0], 'follower_2': [-1.0, -0.6, 0.0]}


def test_triangle_formation_on_the_circle(ros_context, tmp_path):
    nodes = [RobotNode(node_name=name, context=ros_context, parameter_overrides=[
        Parameter('name', value=name), Parameter('initial_pose', value=pose)])
        for name, pose in START.items()]
    nodes.append(LeaderTrajectoryNode(context=ros_context))
    for name, offset in OFFSETS.items():
        nodes.append(FollowerNode(node_name=f'{name}_formation', context=ros_context,
                                  parameter_overrides=[
                                      Parameter('name', value=name),
                                      Parameter('offset', value=offset),
                                      Parameter('robots', value=list(START))]))
    monitor = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('steady_from_s', value=5.0),
        Parameter('output', value=str(tmp_path / 'metrics.json'))])
    nodes.append(monitor)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        metrics = monitor.compute()
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
    assert metrics['leader']['settling_time_s'] < 4.0
    assert metrics['leader']['rms_error_m'] < 0.02
    for name in OFFSETS:
        follower = metrics['followers'][name]
        assert follower['settling_time_s'] < 4.0
        assert follower['rms_formation_error_m'] < 0.02
        assert follower['max_formation_error_m'] < 0.05
