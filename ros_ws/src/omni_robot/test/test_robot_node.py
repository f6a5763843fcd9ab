"""Executor tests of the robot node: private Context, bounded spin loops, teardown in finally."""

import math
import time
from types import SimpleNamespace

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray

from omni_robot.messages import make_gains_message, make_odometry
from omni_robot.robot_node import BROADCAST_TOPIC, RobotNode

pytestmark = pytest.mark.ros


class Harness:
    """A robot node plus a test node that publishes references and records ground truth."""

    def __init__(self, context, initial_pose=(0.5, 0.0, 0.0)):
        self.robot = RobotNode(context=context, parameter_overrides=[
            Parameter('name', value='r1'),
            Parameter('initial_pose', value=list(initial_pose))])
        self.peer = Node('test_peer', context=context)
        self.reference_pub = self.peer.create_publisher(Odometry, '/r1/reference',
                                                        qos_profile_sensor_data)
        self.gains_pub = self.peer.create_publisher(Float64MultiArray, '/r1/gains', 10)
        self.truth = []
        self.broadcast = []
        self.peer.create_subscription(Odometry, '/r1/ground_truth', self.truth.append,
                                      qos_profile_sensor_data)
        self.peer.create_subscription(Odometry, BROADCAST_TOPIC, self.broadcast.append,
                                      qos_profile_sensor_data)
        self.reference = None
        self.peer.create_timer(0.02, self._publish_reference)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.robot)
        self.executor.add_node(self.peer)

    def _publish_reference(self):
        if self.reference is not None:
            stamp = self.peer.get_clock().now().to_msg()
            self.reference_pub.publish(make_odometry(stamp, 'r1', self.reference, (0, 0, 0)))

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def true_position(self):
        p = self.truth[-1].pose.pose.position
        return np.array([p.x, p.y])

    def true_speed(self):
        t = self.truth[-1].twist.twist
        return math.hypot(t.linear.x, t.linear.y)

    def close(self):
        self.executor.shutdown()
        self.robot.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    try:
        yield h
    finally:
        h.close()


def test_holds_still_until_a_reference_arrives(harness, spin):
    assert spin(harness.executor, lambda: len(harness.truth) >= 20, 5.0)
    np.testing.assert_allclose(harness.true_position(), (0.5, 0.0))
    assert harness.true_speed() == 0.0
    assert harness.broadcast[-1].child_frame_id == 'r1'


def test_reaches_a_fixed_reference(harness, spin):
    harness.reference = (0.0, 0.3, 0.2)
    assert spin(harness.executor, lambda: len(harness.truth) > 0 and
                np.linalg.norm(harness.true_position() - (0.0, 0.3)) < 0.005, 8.0)
    yaw = 2 * math.atan2(harness.truth[-1].pose.pose.orientation.z,
                         harness.truth[-1].pose.pose.orientation.w)
    assert yaw == pytest.approx(0.2, abs=0.01)


def test_holds_on_a_stale_reference_and_resumes(harness, spin):
    harness.reference = (5.0, 0.0, 0.0)
    assert spin(harness.executor, lambda: len(harness.truth) > 0 and harness.true_speed() > 0.5,
                5.0)
    harness.reference = None
    stopped_at = time.monotonic()
    assert spin(harness.executor, lambda: harness.true_speed() == 0.0, 2.0)
    assert time.monotonic() - stopped_at < 0.5 + 0.15
    held = harness.true_position()
    harness.spin_for(0.3)
    np.testing.assert_array_equal(harness.true_position(), held)
    harness.reference = (5.0, 0.0, 0.0)
    assert spin(harness.executor, lambda: harness.true_speed() > 0.5, 2.0)


def test_rejects_a_nan_reference_and_keeps_the_last_good_one(harness, spin):
    harness.reference = (1.0, 1.0, 0.0)
    assert spin(harness.executor, lambda: len(harness.truth) > 10, 5.0)
    harness.reference = (math.nan, 1.0, 0.0)
    assert spin(harness.executor, lambda: harness.robot.rejected['non_finite'] >= 5, 3.0)
    for msg in harness.truth:
        assert math.isfinite(msg.pose.pose.position.x)
    np.testing.assert_array_equal(harness.robot.reference[0], (1.0, 1.0, 0.0))


def publish_stamped(harness, pose, stamp_s):
    msg = make_odometry(harness.peer.get_clock().now().to_msg(), 'r1', pose, (0, 0, 0))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(stamp_s % 1 * 1e9)
    harness.reference_pub.publish(msg)


def test_zero_ancient_and_jumping_references_never_move_the_robot(harness, spin):
    # A zero stamp is refused; an ancient one is stale however recently it arrived (its age
    # by stamp), so neither is followed; a reference 20 m away from the tracked one is gated.
    harness.reference = (0.5, 0.0, 0.0)
    assert spin(harness.executor, lambda: harness.robot.reference is not None, 3.0)
    harness.reference = None
    now_s = harness.peer.get_clock().now().nanoseconds * 1e-9
    for k in range(10):  # one at a time: the sensor-data queue keeps 5
        publish_stamped(harness, (3.0, 0.0, 0.0), 0.0)
        publish_stamped(harness, (3.0, 0.0, 0.0), now_s - 100.0 + 0.02 * k)
        harness.spin_for(0.02)
    assert spin(harness.executor, lambda: harness.robot.gate.rejected['zero_stamp'] == 10, 2.0)
    harness.spin_for(0.6)
    assert harness.robot.was_holding and harness.true_speed() == 0.0
    harness.reference = (0.5, 0.0, 0.0)
    assert spin(harness.executor, lambda: not harness.robot.was_holding, 2.0)
    harness.reference = (20.5, 0.0, 0.0)
    assert spin(harness.executor, lambda: harness.robot.gate.rejected['implausible_jump'] >= 3,
                2.0)
    assert np.linalg.norm(harness.true_position() - (0.5, 0.0)) < 1e-6


def test_reference_for_another_robot_is_rejected_and_reported_on_diagnostics(harness, spin):
    reports = []
    harness.peer.create_subscription(DiagnosticArray, '/diagnostics', reports.append, 10)
    stamp = harness.peer.get_clock().now().to_msg()
    harness.reference_pub.publish(make_odometry(stamp, 'r2', (3.0, 3.0, 0.0), (0, 0, 0)))
    assert spin(harness.executor, lambda: harness.robot.rejected['unknown_robot'] == 1, 3.0)
    assert harness.robot.reference is None

    def reported():
        return any(kv.key == 'rejected.unknown_robot' and kv.value == '1'
                   for r in reports for st in r.status for kv in st.values)
    assert spin(harness.executor, reported, 3.0)
    status = reports[-1].status[0]
    assert (status.name, status.hardware_id, status.level) == ('robot: robot', 'r1',
                                                               DiagnosticStatus.WARN)
    assert status.message == 'holding still: no fresh reference'


def test_rejects_bad_gains_and_applies_good_ones(harness, spin):
    harness.gains_pub.publish(Float64MultiArray(data=[1.0] * 8))
    assert spin(harness.executor, lambda: harness.robot.rejected['bad_length'] == 1, 3.0)
    np.testing.assert_array_equal(harness.robot.core.controller.kp, (4.0, 4.0, 4.0))
    harness.gains_pub.publish(Float64MultiArray(data=[2.0] * 3 + [0.1] * 3 + [0.0] * 3))
    assert spin(harness.executor,
                lambda: harness.robot.core.controller.kp.tolist() == [2.0, 2.0, 2.0], 3.0)


def test_a_lead_on_the_gains_topic_weights_the_references_acceleration(harness, spin):
    harness.gains_pub.publish(make_gains_message([2.0] * 3, [0.0] * 3, [0.0] * 3,
                                                 lead=[0.1, 0.1, 0.0]))
    assert spin(harness.executor,
                lambda: harness.robot.core.controller.lead.tolist() == [0.1, 0.1, 0.0], 3.0)
    harness.reference = (0.5, 0.0, 0.0)  # acquired by the plausibility gate first
    assert spin(harness.executor, lambda: harness.robot.reference is not None, 3.0)
    harness.reference = None
    now = harness.peer.get_clock().now().nanoseconds * 1e-9
    for stamp, velocity in ((now, (0.10, 0.0, 0.0)), (now + 0.02, (0.12, -0.01, 0.0))):
        msg = make_odometry(harness.peer.get_clock().now().to_msg(), 'r1', (0.5, 0.0, 0.0),
                            velocity)
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(stamp % 1 * 1e9)
        harness.reference_pub.publish(msg)
    # (0.12 - 0.10, -0.01 - 0) / 0.02 s
    assert spin(harness.executor, lambda: np.allclose(harness.robot.reference_acceleration,
                                                      (1.0, -0.5, 0.0), atol=1e-6), 3.0)


def gains_applied(robot, updates):
    """Whether the robot accepted ``updates`` gains messages and its controller has the last."""
    return robot.gain_updates == updates and robot.applied_gains is robot.controller_gains


def test_a_step_uses_only_what_had_arrived_by_the_previous_tick(harness):
    # Ticks driven by hand (no spinning): the step at a tick moves the plant over the period
    # since the last tick, so a reference or gains arriving in between act one tick later.
    robot = harness.robot
    lines = []
    robot.get_logger = lambda: SimpleNamespace(info=lines.append)
    robot._on_tick()
    robot._on_gains(make_gains_message([2.0] * 3, [0.0] * 3, [0.0] * 3))
    robot.reference = (np.array([0.6, 0.0, 0.0]), np.zeros(3),
                       robot.get_clock().now().nanoseconds * 1e-9)
    robot._on_tick()  # the step since the first tick, which had neither
    np.testing.assert_array_equal(robot.core.controller.kp, 4.0)
    assert robot.was_holding
    robot._on_tick()  # the step since the second tick, which had both
    np.testing.assert_array_equal(robot.core.controller.kp, 2.0)
    assert not robot.was_holding
    assert lines == ['reference received: tracking']  # once, when it was first sampled


def test_the_lead_is_half_a_period_until_a_gains_message_brings_one(harness, spin):
    assert spin(harness.executor, lambda: harness.robot.core is not None, 3.0)
    np.testing.assert_allclose(harness.robot.core.controller.lead, 0.01)  # 50 Hz
    harness.gains_pub.publish(make_gains_message([2.0] * 3, [0.0] * 3, [0.0] * 3,
                                                 lead=[0.1, 0.1, 0.0]))
    assert spin(harness.executor, lambda: gains_applied(harness.robot, 1), 3.0)
    np.testing.assert_allclose(harness.robot.core.controller.lead, (0.1, 0.1, 0.0))
    harness.gains_pub.publish(make_gains_message([3.0] * 3, [0.0] * 3, [0.0] * 3))  # 9 values
    assert spin(harness.executor, lambda: gains_applied(harness.robot, 2), 3.0)
    np.testing.assert_allclose(harness.robot.core.controller.kp, 3.0)
    np.testing.assert_allclose(harness.robot.core.controller.lead, 0.01)


def test_the_reference_moves_to_the_robots_tick_velocity_by_at_most_a_period(harness):
    from rclpy.time import Time
    robot = harness.robot
    robot.reference = (np.array([1.0, 2.0, 0.0]), np.array([0.1, 0.0, 0.0]), 10.0)
    robot.reference_acceleration = np.array([1.0, -0.5, 0.0])
    # Stamped half a period after the robot's tick: moved back along both, the pose by
    # v age + a age^2 / 2 (age -0.01 s).
    pose, velocity = robot.current_reference(Time(nanoseconds=9_990_000_000))
    np.testing.assert_allclose(pose, (1.0 - 0.001 + 0.00005, 2.0 - 0.000025, 0.0), atol=1e-12)
    np.testing.assert_allclose(velocity, (0.1 - 0.01, 0.005, 0.0), atol=1e-12)
    # 0.2 s old (references lost): the velocity accelerates one 50 Hz period, then stays:
    # the pose moves v 0.2 + a 0.02 (0.2 - 0.01) = v 0.2 + a 0.0038.
    pose, velocity = robot.current_reference(Time(nanoseconds=10_200_000_000))
    np.testing.assert_allclose(pose, (1.02 + 0.0038, 2.0 - 0.0019, 0.0), atol=1e-12)
    np.testing.assert_allclose(velocity, (0.1 + 0.02, -0.01, 0.0), atol=1e-12)
    # A reference of this very tick is used as it is.
    pose, velocity = robot.current_reference(Time(nanoseconds=10_000_000_000))
    np.testing.assert_allclose(pose, (1.0, 2.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(velocity, (0.1, 0.0, 0.0), atol=1e-12)


def test_the_moved_reference_equals_its_array_formula(harness):
    # current_reference works in floats; the docstring's formula with arrays, bit for bit,
    # over ages before, within and beyond a period and headings across the wrap.
    from rclpy.time import Time
    from omni_robot.kinematics import predict_pose
    robot, rng = harness.robot, np.random.default_rng(5)
    for heading in (0.3, 3.1, -3.13):
        pose, velocity = np.array([1.0, -2.0, heading]), rng.normal(size=3)
        acceleration = rng.normal(size=3)
        robot.reference, robot.reference_acceleration = (pose, velocity, 10.0), acceleration
        for age in (-0.013, 0.0, 0.007, 0.02, 0.19, 0.9):
            moved, moved_velocity = robot.current_reference(
                Time(nanoseconds=round((10.0 + age) * 1e9)))
            age = min(max(round((10.0 + age) * 1e9) * 1e-9 - 10.0, -0.5), 0.5)
            phase = min(max(age, -0.02), 0.02)
            mean = velocity if age == 0.0 else \
                velocity + (phase - 0.5 * phase * phase / age) * acceleration
            np.testing.assert_array_equal(moved, predict_pose(pose, mean, age))
            np.testing.assert_array_equal(moved_velocity, velocity + phase * acceleration)


def test_gain_parameters_are_initial_gains_checked_like_the_topic(harness, ros_context):
    # One truth: the parameters are the initial gains, read-only after the start; the gains
    # topic changes the gains; both go through validate_gains with the same limits.
    result = harness.robot.set_parameters([Parameter('kp', value=[3.0, 3.0, 3.0])])[0]
    assert not result.successful and 'read-only' in result.reason
    with pytest.raises(ValueError, match=r'kd \[1.2, 1.2, 1.2\] exceeds max_kd 0.9'):
        RobotNode(context=ros_context, parameter_overrides=[
            Parameter('name', value='r2'), Parameter('kd', value=[1.2, 1.2, 1.2])])
    from omni_robot.messages import MessageRejected, gains_from_message
    with pytest.raises(MessageRejected, match=r'kd \[1.2, 1.2, 1.2\] exceeds max_kd 0.9'):
        gains_from_message(Float64MultiArray(data=[2.0] * 3 + [0.1] * 3 + [1.2] * 3), 50.0)


def test_published_wheel_speeds_integrated_with_pinv_reproduce_ground_truth(harness, spin):
    from sensor_msgs.msg import JointState
    from omni_robot.kinematics import wheel_matrix_pinv
    from omni_robot.messages import quaternion_to_yaw
    wheels = []
    harness.peer.create_subscription(JointState, '/r1/wheel_speeds', wheels.append,
                                     qos_profile_sensor_data)
    harness.reference = (0.0, 1.0, 1.0)
    assert spin(harness.executor, lambda: len(wheels) > 100, 10.0)
    def nanoseconds(msg):  # exact integer stamps: float seconds since 1970 lose ~0.2 us
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec

    truth = {nanoseconds(m): m for m in harness.truth}
    speeds = {nanoseconds(m): np.array(m.velocity) for m in wheels}
    stamps = sorted(set(truth) & set(speeds))
    assert len(stamps) > 90 and wheels[0].name == ['wheel_1', 'wheel_2', 'wheel_3', 'wheel_4']

    def pose_of(msg):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        return np.array([p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w)])

    pose = pose_of(truth[stamps[0]])
    moved = 0.0
    for previous, stamp in zip(stamps, stamps[1:]):
        if stamp - previous > 30_000_000:  # a sample lost on the way: start again from truth
            pose = pose_of(truth[stamp])
            continue
        step = (stamp - previous) * 1e-9 * wheel_matrix_pinv(pose[2]) @ (0.0508 * speeds[stamp])
        pose = pose + step
        moved += np.linalg.norm(step[:2])
        np.testing.assert_allclose(pose, pose_of(truth[stamp]), atol=1e-9)
    assert moved > 0.3


def test_whole_numbers_for_float_parameters_are_accepted_strings_are_not(ros_context):
    from rclpy.exceptions import InvalidParameterTypeException
    robot = RobotNode(context=ros_context, parameter_overrides=[
        Parameter('name', value='r3'), Parameter('rate_hz', value=50),
        Parameter('initial_pose', value=[1, 0, 0])])
    try:
        assert robot.params['rate_hz'] == 50.0 and isinstance(robot.params['rate_hz'], float)
        assert robot.params['initial_pose'] == [1.0, 0.0, 0.0]
        result = robot.set_parameters([Parameter('reference_timeout', value=1)])[0]
        assert result.successful and robot.get_parameter('reference_timeout').value == 1.0
    finally:
        robot.destroy_node()
    with pytest.raises(InvalidParameterTypeException, match="'rate_hz'"):
        RobotNode(context=ros_context, parameter_overrides=[
            Parameter('name', value='r4'), Parameter('rate_hz', value='fifty')])
