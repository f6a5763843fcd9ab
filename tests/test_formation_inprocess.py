"""Three robots, the leader trajectory, two followers and the monitor in one executor."""

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray

from formation_broadcast.follower_node import FollowerNode
from formation_broadcast.leader_trajectory_node import LeaderTrajectoryNode
from formation_broadcast.monitor_node import MARKERS_TOPIC, MonitorNode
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
    received = []
    monitor.create_subscription(MarkerArray, MARKERS_TOPIC, received.append, 10)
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
    check_markers(received)


def check_markers(received):
    """10 Hz of MarkerArrays in ``world``: per robot footprint, heading, name, trail; the
    formation polygon and the leader's reference."""
    assert 80 <= len(received) <= 101
    last = {(m.ns, m.id): m for m in received[-1].markers}
    assert set(last) == {(ns, i) for ns in ('footprint', 'heading', 'name', 'trail')
                         for i in range(3)} | {('formation', 0), ('reference', 0)}
    assert {m.header.frame_id for m in received[-1].markers} == {'world'}
    assert [last[('name', i)].text for i in range(3)] == list(START)
    assert last[('heading', 0)].type == Marker.ARROW and len(last[('heading', 0)].points) == 2
    polygon = last[('formation', 0)].points
    assert len(polygon) == 4 and (polygon[0].x, polygon[0].y) == (polygon[3].x, polygon[3].y)
    assert len(last[('trail', 1)].points) > 50     # 10 Hz for ~9 s, a moving robot
    leader = last[('footprint', 0)].points[0]
    reference = last[('reference', 0)].pose.position
    assert abs(leader.x - reference.x) < 0.3 and abs(leader.y - reference.y) < 0.3
