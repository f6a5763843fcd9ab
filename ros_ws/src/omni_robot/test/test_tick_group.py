"""The simulated robots of a container tick from one timer per rate, in the order they joined;
one that raises does not keep the others from their ticks."""

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from omni_robot.robot_core import RobotCore
from omni_robot.robot_node import RobotNode
from omni_robot.tick_group import periodic_tick

pytestmark = pytest.mark.ros


def test_a_container_ticks_one_rate_from_one_timer_in_joining_order(ros_context, spin, sharing):
    nodes = [Node(f'n{k}', context=ros_context) for k in range(3)]
    calls = []
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        timers = [periodic_tick(nodes[0], 0.02, lambda: calls.append('a')),
                  periodic_tick(nodes[1], 0.02, lambda: calls.append('b')),
                  periodic_tick(nodes[2], 0.04, lambda: calls.append('slow'))]
        for node in nodes:
            executor.add_node(node)
        assert spin(executor, lambda: calls.count('b') >= 4, 5.0)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
    assert timers[0] is timers[1] and timers[2] is not timers[0]
    fast = [c for c in calls if c != 'slow']
    assert fast[:8] == ['a', 'b'] * 4 and 1 <= calls.count('slow') <= 3


def test_a_raising_tick_does_not_keep_the_others_from_theirs(ros_context, sharing):
    node = Node('n', context=ros_context)
    calls = []

    def failing():
        calls.append('failing')
        raise RuntimeError('a bug in one robot')
    try:
        periodic_tick(node, 0.02, failing)
        timer = periodic_tick(node, 0.02, lambda: calls.append('other'))
        with pytest.raises(RuntimeError, match='a bug in one robot'):
            timer.callback()
    finally:
        node.destroy_node()
    assert calls == ['failing', 'other']


def count_core_steps(monkeypatch):
    """The batch shape of every RobotCore step from now on (``()``: one robot alone)."""
    shapes, step = [], RobotCore.step

    def counted(core, *args):
        shapes.append(np.shape(core.plant.pose)[:-1])
        return step(core, *args)
    monkeypatch.setattr(RobotCore, 'step', counted)
    return shapes


def robots(context, *names):
    return [RobotNode(context=context, parameter_overrides=[Parameter('name', value=name)])
            for name in names]


def test_robot_nodes_in_a_container_share_their_timer(ros_context, sharing):
    nodes = robots(ros_context, 'r1', 'r2')
    try:
        assert nodes[0].timer is nodes[1].timer
    finally:
        for node in nodes:
            node.destroy_node()


def test_a_robot_that_ticks_last_steps_after_the_batch_with_its_own_clock(ros_context, sharing,
                                                                          monkeypatch):
    # The leader's robot (tick_last, set by the run script): its broadcast carries the state
    # of a clock reading after the container's other robots have stepped, not before.
    nodes = robots(ros_context, 'r1', 'r2') + [RobotNode(
        context=ros_context, parameter_overrides=[Parameter('name', value='leader'),
                                                  Parameter('tick_last', value=True)])]
    shapes = count_core_steps(monkeypatch)
    try:
        assert nodes[0].timer is nodes[1].timer is nodes[2].timer  # one timer
        for _ in range(2):
            nodes[0].timer.callback()
    finally:
        for node in nodes:
            node.destroy_node()
    assert shapes == [(2,), (), (2,), ()]  # the batch of two, then the leader's own step
    assert [node.published for node in nodes] == [2, 2, 2]
    assert nodes[0].last_tick_time.nanoseconds == nodes[1].last_tick_time.nanoseconds \
        < nodes[2].last_tick_time.nanoseconds


def test_robot_nodes_elsewhere_have_timers_of_their_own(ros_context):
    nodes = robots(ros_context, 'r1', 'r2')
    try:
        assert nodes[0].timer is not nodes[1].timer
    finally:
        for node in nodes:
            node.destroy_node()


def test_robots_of_a_container_step_their_cores_as_one_batch(ros_context, sharing,
                                                              monkeypatch):
    nodes = robots(ros_context, 'r1', 'r2', 'r3')
    shapes = count_core_steps(monkeypatch)
    try:
        for _ in range(3):
            nodes[0].timer.callback()
    finally:
        for node in nodes:
            node.destroy_node()
    assert shapes == [(3,)] * 3  # one configuration, one dt, all holding: one batch a tick
    assert [node.published for node in nodes] == [3, 3, 3]
    assert len({node.last_tick_time.nanoseconds for node in nodes}) == 1  # one clock reading
