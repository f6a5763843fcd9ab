"""Three robots, the leader trajectory, two followers and the monitor in one executor, on a
simulated clock the test advances.

On the wall clock a stall of the test process (0.5 s once in CI, stop 24) stops the trajectory
and re-acquires the reference, a transient the settling time then reports. On ``/clock`` the
nodes only see time the loop has let pass, so the machine's load cannot move the figures; the
multi-process runs in ``test_run_script.py`` keep the wall clock.
"""

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor, TimeoutException
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray

from formation_broadcast.follower_node import FollowerNode
from formation_broadcast.leader_trajectory_node import LeaderTrajectoryNode
from formation_broadcast.monitor_node import MARKERS_TOPIC, MonitorNode
from omni_robot.robot_node import RobotNode

pytestmark = [pytest.mark.ros, pytest.mark.slow]

START = {'leader': [1.25, -0.5, 0.0], 'follower_1': [0.3, 0.2, 0.0],
         'follower_2': [1.0, -1.6, 0.0]}
OFFSETS = {'follower_1': [-1.0, 0.6, 0.0], 'follower_2': [-1.0, -0.6, 0.0]}
CLOCK_START_S = 1000.0
CLOCK_STEP_S = 0.005    # a quarter of the nodes' 50 Hz period
RUN_SECONDS = 10.0
SIM_TIME = Parameter('use_sim_time', value=True)


def spin_until_idle(executor, quiet_s=0.003):
    """Run ready callbacks until none is ready for ``quiet_s`` (messages in flight arrive)."""
    while True:
        try:
            handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=quiet_s)
        except TimeoutException:
            return
        handler()
        handler.result()


def run_on_sim_clock(executor, clock_node, seconds):
    """Publish ``/clock`` from ``CLOCK_START_S`` in ``CLOCK_STEP_S`` steps, each run to idle."""
    publisher = clock_node.create_publisher(Clock, '/clock', 10)
    for k in range(int(round(seconds / CLOCK_STEP_S)) + 1):
        message = Clock()
        nanoseconds = round((CLOCK_START_S + k * CLOCK_STEP_S) * 1e9)
        message.clock.sec, message.clock.nanosec = divmod(nanoseconds, 1_000_000_000)
        publisher.publish(message)
        spin_until_idle(executor)


def test_triangle_formation_on_the_circle(ros_context, tmp_path):
    nodes = [RobotNode(node_name=name, context=ros_context, parameter_overrides=[
        Parameter('name', value=name), Parameter('initial_pose', value=pose), SIM_TIME])
        for name, pose in START.items()]
    nodes.append(LeaderTrajectoryNode(context=ros_context, parameter_overrides=[SIM_TIME]))
    for name, offset in OFFSETS.items():
        nodes.append(FollowerNode(node_name=f'{name}_formation', context=ros_context,
                                  parameter_overrides=[
                                      Parameter('name', value=name),
                                      Parameter('offset', value=offset),
                                      Parameter('robots', value=list(START)), SIM_TIME]))
    monitor = MonitorNode(context=ros_context, parameter_overrides=[
        Parameter('steady_from_s', value=5.0),
        Parameter('output', value=str(tmp_path / 'metrics.json')), SIM_TIME])
    nodes.append(monitor)
    received = []
    monitor.create_subscription(MarkerArray, MARKERS_TOPIC, received.append, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        for node in nodes:
            executor.add_node(node)
        run_on_sim_clock(executor, monitor, RUN_SECONDS)
        metrics = monitor.compute()
        end_s = monitor.get_clock().now().nanoseconds * 1e-9
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
    assert end_s == pytest.approx(CLOCK_START_S + RUN_SECONDS)
    assert metrics['leader']['settling_time_s'] < 4.0
    assert metrics['leader']['rms_error_m'] < 0.02
    for name in OFFSETS:
        follower = metrics['followers'][name]
        assert follower['settling_time_s'] < 4.0
        assert follower['rms_formation_error_m'] < 0.02
        assert follower['max_formation_error_m'] < 0.05
    check_markers(received)


def check_markers(received):
    """10 Hz of MarkerArrays in ``world``: per robot footprint, heading, name; the formation
    polygon and the leader's reference; the trails in every tenth (1 Hz)."""
    assert 80 <= len(received) <= 101
    assert {(m.ns, m.id) for m in received[-1].markers} == {
        (ns, i) for ns in ('footprint', 'heading', 'name') for i in range(3)} | {
        ('formation', 0), ('reference', 0)}
    with_trails = [k for k, array in enumerate(received)
                   if any(m.ns == 'trail' for m in array.markers)]
    assert with_trails[0] == 0 and set(np.diff(with_trails)) == {10}
    last = {}  # what a viewer shows: each marker as last received
    for array in received:
        last.update({(m.ns, m.id): m for m in array.markers})
    assert {m.header.frame_id for m in last.values()} == {'world'}
    assert [last[('name', i)].text for i in range(3)] == list(START)
    assert last[('heading', 0)].type == Marker.ARROW and len(last[('heading', 0)].points) == 2
    polygon = last[('formation', 0)].points
    assert len(polygon) == 4 and (polygon[0].x, polygon[0].y) == (polygon[3].x, polygon[3].y)
    assert len(last[('trail', 1)].points) > 50     # 10 Hz for ~9 s, a moving robot
    leader = last[('footprint', 0)].points[0]
    reference = last[('reference', 0)].pose.position
    assert abs(leader.x - reference.x) < 0.3 and abs(leader.y - reference.y) < 0.3
