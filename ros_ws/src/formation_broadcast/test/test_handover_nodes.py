"""Executor test of leader handover across two follower nodes and its diagnostics."""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from std_msgs.msg import Header, String

from formation_broadcast.follower_node import HANDOVER_QOS, FollowerNode
from formation_broadcast.leader_trajectory_node import LATCHED_QOS
from formation_broadcast.scenario import HANDOVER_TOPIC, TRAJECTORY_CLOCK_TOPIC
from omni_robot.messages import make_odometry, pose_velocity_from_odometry

pytestmark = pytest.mark.ros
ROBOTS = ['leader', 'f1', 'f2']
#: Fixed broadcast poses of the fake robots (the followers only see the broadcast).
POSES = {'leader': (2.0, 1.0, 0.0), 'f1': (1.0, 1.6, 0.0), 'f2': (1.0, 0.4, 0.0)}


def follower(context, name, offset):
    return FollowerNode(node_name=f'{name}_formation', context=context, parameter_overrides=[
        Parameter('name', value=name), Parameter('robots', value=ROBOTS),
        Parameter('offset', value=offset), Parameter('offset_frame', value='world'),
        Parameter('leader_timeout', value=0.2), Parameter('handover_timeout', value=0.5),
        Parameter('successors', value=['f1', 'f2'])])


class Formation:
    def __init__(self, context):
        self.f1 = follower(context, 'f1', [-1.0, 0.6, 0.0])
        self.f2 = follower(context, 'f2', [-1.0, -0.6, 0.0])
        self.peer = Node('peer', context=context)
        self.broadcast = self.peer.create_publisher(Odometry, '/formation/odom',
                                                    qos_profile_sensor_data)
        self.clock = self.peer.create_publisher(Header, TRAJECTORY_CLOCK_TOPIC, LATCHED_QOS)
        self.origin_s = self.peer.get_clock().now().nanoseconds * 1e-9
        self.clock.publish(Header(stamp=Time(nanoseconds=round(self.origin_s * 1e9)).to_msg()))
        self.references = {'f1': [], 'f2': []}
        for name, store in self.references.items():
            self.peer.create_subscription(Odometry, f'/{name}/reference', store.append,
                                          qos_profile_sensor_data)
        self.changes = []
        self.peer.create_subscription(String, HANDOVER_TOPIC,
                                      lambda m: self.changes.append(m.data), HANDOVER_QOS)
        self.diagnostics = {}
        self.peer.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.leader_alive = True
        self.peer.create_timer(0.02, self._tick)
        self.executor = SingleThreadedExecutor(context=context)
        for node in (self.f1, self.f2, self.peer):
            self.executor.add_node(node)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def _tick(self):
        stamp = self.peer.get_clock().now().to_msg()
        for name, pose in POSES.items():
            if name != 'leader' or self.leader_alive:
                self.broadcast.publish(make_odometry(stamp, name, pose, (0.0, 0.0, 0.0)))

    def reference(self, name):
        store = self.references[name]
        return pose_velocity_from_odometry(store[-1])[0] if store else None

    def close(self):
        self.executor.shutdown()
        for node in (self.f1, self.f2, self.peer):
            node.destroy_node()


@pytest.fixture
def formation(ros_context):
    f = Formation(ros_context)
    try:
        yield f
    finally:
        f.close()


def near(pose, expected):
    return pose is not None and np.allclose(pose, expected, atol=1e-6)


def on_circle(pose):
    return pose is not None and abs(math.hypot(pose[0], pose[1]) - 1.75) < 1e-6 \
        and abs(pose[2] - math.pi / 4) < 1e-9


def test_successor_takes_over_the_trajectory_and_the_leader_resumes(formation, spin):
    ex = formation.executor
    assert spin(ex, lambda: near(formation.reference('f1'), (1.0, 1.6, 0.0)) and
                near(formation.reference('f2'), (1.0, 0.4, 0.0)), 5.0)
    formation.leader_alive = False
    # f1 leads on the installed circle at the trajectory clock's time; f2 re-forms on f1.
    assert spin(ex, lambda: on_circle(formation.reference('f1')) and
                near(formation.reference('f2'), (0.0, 1.0, 0.0)), 3.0)
    assert formation.f1.leading and formation.f2.leader == 'f1'
    assert spin(ex, lambda: formation.diagnostics.get('f1_formation: follower', {})
                .get('state') == 'leading' and formation.diagnostics.get(
                    'f2_formation: follower', {}).get('leader') == 'f1', 3.0)
    formation.leader_alive = True
    assert spin(ex, lambda: near(formation.reference('f1'), (1.0, 1.6, 0.0)) and
                near(formation.reference('f2'), (1.0, 0.4, 0.0)), 3.0)
    assert formation.f1.leader == formation.f2.leader == 'leader'
    assert spin(ex, lambda: len(formation.changes) == 4, 2.0)
    assert sorted(c.split(': ')[0] for c in formation.changes) == ['f1', 'f1', 'f2', 'f2']
    assert sum('leader -> f1 (leader silent for' in c for c in formation.changes) == 2
    assert sum('f1 -> leader (leader is back)' in c for c in formation.changes) == 2
    assert formation.diagnostics['f1_formation: follower']['handovers'] in ('1', '2')


def test_handover_timeout_must_exceed_leader_timeout(ros_context):
    with pytest.raises(ValueError, match=r'handover_timeout \(0.3 s\) must exceed '
                                         r'leader_timeout \(0.5 s\)'):
        FollowerNode(context=ros_context, parameter_overrides=[
            Parameter('name', value='f1'), Parameter('successors', value=['f1']),
            Parameter('leader_timeout', value=0.5), Parameter('handover_timeout', value=0.3)])


def test_a_runtime_change_against_the_handover_timeout_is_refused_not_fatal(ros_context):
    # handover_timeout is 1 s: raising leader_timeout to 2 s must be refused (it used to be
    # accepted, and the next leader_name change raised inside the callback).
    follower = FollowerNode(context=ros_context, parameter_overrides=[
        Parameter('name', value='f1'), Parameter('robots', value=['leader', 'f1', 'f2', 'f3']),
        Parameter('successors', value=['f1', 'f2'])])
    try:
        result = follower.set_parameters([Parameter('leader_timeout', value=2.0)])[0]
        assert not result.successful
        assert result.reason == 'handover_timeout (1 s) must exceed leader_timeout (2 s)'
        assert follower.params['leader_timeout'] == 0.5
        result = follower.set_parameters([Parameter('leader_name', value='f2')])[0]
        assert result.reason == "leader_name 'f2' must not be one of successors ['f1', 'f2']"
        result = follower.set_parameters([Parameter('leader_name', value='f3')])[0]
        assert result.successful and follower.leader == 'f3'
        assert follower.succession.original == 'f3'
    finally:
        follower.destroy_node()
