import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray

from omni_robot.messages import (MessageRejected, gains_from_message, make_gains_message,
                                 make_odometry, pose_velocity_from_odometry, quaternion_to_yaw,
                                 yaw_to_quaternion)


def test_yaw_quaternion_round_trip():
    for yaw in np.linspace(-3.1, 3.1, 21):
        assert quaternion_to_yaw(*yaw_to_quaternion(yaw)) == pytest.approx(yaw)


def test_odometry_round_trip_and_covariance_layout():
    cov = np.array([[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]])
    msg = make_odometry(Odometry().header.stamp, 'leader', (1.0, 2.0, 0.5), (0.1, 0.2, 0.3), cov)
    assert msg.header.frame_id == 'world' and msg.child_frame_id == 'leader'
    full = np.array(msg.pose.covariance).reshape(6, 6)
    assert full[0, 0] == 1.0 and full[1, 5] == 0.3 and full[5, 5] == 3.0 and full[2, 2] == 0.0
    pose, velocity = pose_velocity_from_odometry(msg)
    np.testing.assert_allclose(pose, (1.0, 2.0, 0.5))
    np.testing.assert_allclose(velocity, (0.1, 0.2, 0.3))


def odom(**changes):
    msg = make_odometry(Odometry().header.stamp, 'leader', (1.0, 2.0, 0.5), (0.1, 0.2, 0.3))
    for path, value in changes.items():
        target = msg
        parts = path.split('__')
        for part in parts[:-1]:
            target = getattr(target, part)
        setattr(target, parts[-1], value)
    return msg


@pytest.mark.parametrize('changes, reason', [
    ({'header__frame_id': 'map'}, 'wrong_frame'),
    ({'pose__pose__position__x': math.nan}, 'non_finite'),
    ({'twist__twist__angular__z': math.inf}, 'non_finite'),
    ({'pose__pose__orientation__w': 0.5}, 'bad_quaternion'),
    ({'pose__pose__position__y': 5000.0}, 'out_of_range'),
    ({'twist__twist__linear__x': 500.0}, 'out_of_range'),
    # Finite values whose sum overflows (one sum stands for the finiteness checks).
    ({'pose__pose__position__x': 1.7e308, 'pose__pose__position__y': 1.7e308},
     'out_of_range'),
    ({'pose__pose__position__x': 1.7e308, 'pose__pose__position__y': -math.inf},
     'non_finite'),
])
def test_bad_odometry_is_rejected_with_its_reason(changes, reason):
    with pytest.raises(MessageRejected) as info:
        pose_velocity_from_odometry(odom(**changes))
    assert info.value.reason == reason


def test_gains_message_round_trip():
    msg = make_gains_message((1, 2, 3), (4, 5, 6), (7, 8, 9))
    assert [d.label for d in msg.layout.dim] == ['gain', 'axis']
    kp, ki, kd, plant_gain, lead = gains_from_message(msg, max_gain=100.0, max_kd=10.0)
    np.testing.assert_array_equal(np.concatenate([kp, ki, kd]), np.arange(1, 10))
    np.testing.assert_array_equal(plant_gain, np.ones(3))  # 9 values: the nominal robot
    np.testing.assert_array_equal(lead, np.zeros(3))  # and no lead


def test_gains_message_carries_the_plant_gain_last():
    msg = make_gains_message((1, 2, 3), (4, 5, 6), (0.1, 0.2, 0.3), (0.8, 0.9, 1.25))
    assert [(d.label, d.size) for d in msg.layout.dim] == [('gain', 4), ('axis', 3)]
    *gains, plant_gain, lead = gains_from_message(msg, max_gain=100.0)
    np.testing.assert_array_equal(np.concatenate(gains), [1, 2, 3, 4, 5, 6, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(plant_gain, [0.8, 0.9, 1.25])
    np.testing.assert_array_equal(lead, np.zeros(3))


def test_gains_message_carries_the_lead_after_the_plant_gain():
    msg = make_gains_message((1, 2, 3), (4, 5, 6), (0.1, 0.2, 0.3), lead=(0.1, 0.1, 0.05))
    assert [(d.label, d.size) for d in msg.layout.dim] == [('gain', 5), ('axis', 3)]
    *_, plant_gain, lead = gains_from_message(msg, max_gain=100.0)
    np.testing.assert_array_equal(plant_gain, np.ones(3))  # no plant gain given: nominal
    np.testing.assert_array_equal(lead, [0.1, 0.1, 0.05])


@pytest.mark.parametrize('data, message', [
    ([1.0] * 8, 'bad_length: expected 9, 12 or 15 gains, got 8'),
    ([1.0] * 6 + [0.1] * 3 + [1.0] * 3 + [0.1, -0.1, 0.0],
     r'out_of_range: lead must be in \[0, 1\] s'),
    ([1.0] * 6 + [0.1] * 3 + [1.0] * 3 + [0.1, math.nan, 0.0], 'non_finite'),
    ([1.0] * 6 + [0.1] * 3 + [1.0, 1.0, 0.05], r'out_of_range: plant gain \[1.0, 1.0, 0.05\]'),
    ([1.0] * 6 + [0.1] * 3 + [1.0, math.inf, 1.0], 'non_finite'),
    ([1.0] * 8 + [math.nan], 'non_finite'),
    ([0.0] + [1.0] * 8, r'out_of_range: kp must be > 0, got \[0.0, 1.0, 1.0\]'),
    ([1.0] * 3 + [-1.0] + [1.0] * 5, 'out_of_range'),
    ([1.0] * 8 + [1e9], r'out_of_range: kd \[1.0, 1.0, 1000000000.0\] exceeds max_gain 100'),
    ([1.0] * 8 + [0.95], r'out_of_range: kd \[1.0, 1.0, 0.95\] exceeds max_kd 0.9'),
])
def test_bad_gains_are_rejected(data, message):
    with pytest.raises(MessageRejected, match=message):
        gains_from_message(Float64MultiArray(data=data), max_gain=100.0)


def test_odometry_twist_is_written_in_the_body_frame_and_read_back_in_the_world():
    # Heading +90 deg, moving along world +x at 1 m/s and turning at 0.5 rad/s: in the body
    # frame that is 1 m/s to the robot's right (-y).
    msg = make_odometry(Odometry().header.stamp, 'r1', (2.0, 1.0, math.pi / 2), (1.0, 0.0, 0.5))
    twist = msg.twist.twist
    assert (twist.linear.x, twist.linear.y, twist.angular.z) == pytest.approx((0.0, -1.0, 0.5))
    _, velocity = pose_velocity_from_odometry(msg)
    np.testing.assert_allclose(velocity, (1.0, 0.0, 0.5), atol=1e-12)
    _, as_recorded_before = pose_velocity_from_odometry(msg, twist_frame='world')
    np.testing.assert_allclose(as_recorded_before, (0.0, -1.0, 0.5), atol=1e-12)
    with pytest.raises(ValueError, match="twist_frame must be one of"):
        pose_velocity_from_odometry(msg, twist_frame='map')


@pytest.mark.parametrize('name', ['', 'r', 'leader', 'follower_1', 'robot_with_a_long_name_x'])
@pytest.mark.parametrize('frame', ['world', 'map', 'w'])
def test_child_frame_id_from_cdr_matches_rclpy(name, frame):
    from rclpy.serialization import serialize_message
    from omni_robot.messages import child_frame_id_from_cdr
    msg = make_odometry(Odometry().header.stamp, name, (1.0, 2.0, 0.3), (0.1, 0.0, 0.0))
    msg.header.frame_id = frame  # the alignment of child_frame_id depends on its length
    assert child_frame_id_from_cdr(serialize_message(msg)) == name


def fields(msg):
    """Every field of an Odometry (or of odometry_from_cdr's view) as a flat tuple."""
    p, t = msg.pose, msg.twist
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
            msg.child_frame_id, p.pose.position.x, p.pose.position.y, p.pose.position.z,
            p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
            p.pose.orientation.w, *p.covariance, t.twist.linear.x, t.twist.linear.y,
            t.twist.linear.z, t.twist.angular.x, t.twist.angular.y, t.twist.angular.z,
            *t.covariance)


@pytest.mark.parametrize('name', ['r', 'leader', 'follower_12', 'abcdefg'])
@pytest.mark.parametrize('frame', ['world', 'map', 'w', 'odom_abc'])
def test_odometry_from_cdr_equals_rclpy_field_by_field(name, frame):
    from rclpy.serialization import deserialize_message, serialize_message
    from omni_robot.messages import odometry_from_cdr
    rng = np.random.default_rng(len(name) * 7 + len(frame))
    msg = make_odometry(Odometry().header.stamp, name, rng.normal(size=3), rng.normal(size=3),
                        covariance=np.diag(rng.random(3)))
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1797466649, 123456789
    msg.header.frame_id = frame  # moves the doubles' alignment
    msg.twist.covariance = rng.normal(size=36).tolist()
    msg.pose.pose.position.z = 0.25
    data = serialize_message(msg)
    assert fields(odometry_from_cdr(data)) == fields(deserialize_message(data, Odometry))
    with pytest.raises(MessageRejected, match=r'malformed: truncated at byte \d+$'):
        odometry_from_cdr(data[:-9])


def test_a_decoded_broadcast_cannot_be_changed_by_one_of_its_readers():
    # The hub hands one decoded message to every node of a container that reads its sender.
    from omni_robot.messages import odometry_from_cdr, odometry_to_cdr
    msg = odometry_from_cdr(odometry_to_cdr(Odometry().header.stamp, 'leader', (1.0, 2.0, 0.3),
                                            (0.5, 0.0, 0.1)))
    with pytest.raises(AttributeError):
        msg.pose.pose.position.x = 5.0
    with pytest.raises(AttributeError):
        msg.child_frame_id = 'intruder'
    assert msg.pose.pose.position.x == 1.0 and msg.child_frame_id == 'leader'


@pytest.mark.parametrize('data, why', [
    (b'', 'not a CDR message'),
    (b'\x00\x07\x00\x00' + bytes(40), 'not a CDR message'),
    (b'\x00\x01\x00\x00' + bytes(8), 'truncated at byte 12'),  # before a string's length
    (b'\x00\x01\x00\x00' + bytes(8) + (1000).to_bytes(4, 'little') + bytes(20),
     'bad string of length 1000'),
    (b'\x00\x01\x00\x00' + bytes(8) + (2).to_bytes(4, 'little') + b'ab' + bytes(8),
     'bad string of length 2'),  # no terminating NUL
])
def test_malformed_bytes_are_rejected_not_a_crash(data, why):
    from omni_robot.messages import child_frame_id_from_cdr
    with pytest.raises(MessageRejected, match=f'malformed: {why}'):
        child_frame_id_from_cdr(data)


def test_the_body_twist_is_turned_as_body_to_world_turns_it():
    from omni_robot.kinematics import body_to_world
    rng = np.random.default_rng(2)
    for yaw, body in zip(rng.uniform(-3.1, 3.1, 30), rng.normal(size=(30, 3))):
        msg = odom()
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = yaw_to_quaternion(yaw)[2:]
        (msg.twist.twist.linear.x, msg.twist.twist.linear.y,
         msg.twist.twist.angular.z) = body.tolist()
        pose, velocity = pose_velocity_from_odometry(msg)
        np.testing.assert_array_equal(velocity, body_to_world(pose[2], body))


@pytest.mark.parametrize('count', [9, 12, 15])
def test_accepted_gains_take_the_float_path_with_the_same_result(count, monkeypatch):
    from omni_robot import messages
    accepted = messages._accepted_gains
    rng = np.random.default_rng(count)
    blocks = [rng.uniform(0.5, 2.0, 3), rng.uniform(0.0, 0.5, 3), rng.uniform(0.0, 0.5, 3),
              rng.uniform(0.5, 1.5, 3), rng.uniform(0.0, 0.1, 3)]
    msg = Float64MultiArray(data=np.concatenate(blocks)[:count].tolist())
    fast = gains_from_message(msg, max_gain=10.0, max_kd=0.9, default_lead=(0.01, 0.0, 0.0))
    monkeypatch.setattr(messages, '_accepted_gains', lambda *args: None)
    slow = gains_from_message(msg, max_gain=10.0, max_kd=0.9, default_lead=(0.01, 0.0, 0.0))
    for a, b in zip(fast, slow):
        assert a.dtype == b.dtype == float
        np.testing.assert_array_equal(a, b)
    # On the edges of every rule the float path accepts what the arrays accept.
    edges = [10.0] * 3 + [0.0] * 3 + [0.9] * 3 + [0.1, 10.0, 1.0] + [0.0, 1.0, 0.5]
    assert accepted(edges, 10.0, 0.9) is not None
    for index, value in [(0, 0.0), (3, -1e-12), (6, 0.9 + 1e-12), (9, 0.0999), (14, 1.01),
                         (2, math.nan), (1, 10.000001)]:
        assert accepted(edges[:index] + [value] + edges[index + 1:], 10.0, 0.9) is None


@pytest.mark.parametrize('nanoseconds', [0, 999_999_999, 1_000_000_000, 1797466649_123456789])
def test_stamp_from_ns_is_rclpys_stamp(nanoseconds):
    from rclpy.time import Time
    from omni_robot.messages import stamp_from_ns
    stamp, expected = stamp_from_ns(nanoseconds), Time(nanoseconds=nanoseconds).to_msg()
    assert (stamp.sec, stamp.nanosec) == (expected.sec, expected.nanosec)


def test_an_odometry_is_written_alike_from_arrays_lists_and_float32():
    from omni_robot.messages import odometry_to_cdr, pose_covariance_6x6, stamp_from_ns
    stamp = stamp_from_ns(1797466649_123456789)
    pose, velocity = np.array([1.25, -0.5, 3.1]), np.array([0.3, -0.2, 0.05])
    covariance = np.diag([0.04, 0.01, 0.002])
    written = odometry_to_cdr(stamp, 'r', pose, velocity, covariance)
    assert odometry_to_cdr(stamp, 'r', pose.tolist(), tuple(velocity), covariance.tolist()) \
        == written
    narrow = odometry_to_cdr(stamp, 'r', pose.astype(np.float32), velocity.astype(np.float32))
    assert narrow == odometry_to_cdr(stamp, 'r', [float(v) for v in pose.astype(np.float32)],
                                     [float(v) for v in velocity.astype(np.float32)])
    with pytest.raises(ValueError, match=r'must be 3x3, got shape \(2, 2\)'):
        pose_covariance_6x6(np.eye(2))
