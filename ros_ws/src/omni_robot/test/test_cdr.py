"""The CDR writers and readers against rclpy's serialization and rosbags' (independent).

``serialize_message`` is no byte-for-byte reference: rmw_fastrtps leaves the alignment padding
uninitialised and pads after an empty ``float64`` sequence, which a publish does not (a
published ``JointState`` is 152 bytes on the wire, ``serialize_message`` writes 156, and rosbags
refuses those as a size mismatch). So what the writers write must deserialize with rclpy to the
message it stands for and be exactly what rosbags writes for it (zero padding, none after an
empty sequence), which is how the recorder's bags are read.
"""

import math

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Float64MultiArray

from omni_robot.cdr import CdrError, CdrReader, CdrWriter
from omni_robot.messages import (MessageRejected, float64_array_from_cdr, float64_array_to_cdr,
                                 gains_to_cdr, make_gains_message, make_odometry,
                                 make_twist_stamped, make_wheel_state, odometry_to_cdr,
                                 twist_stamped_from_cdr, twist_stamped_to_cdr,
                                 wheel_state_to_cdr)

ROSBAGS = get_typestore(Stores.ROS2_JAZZY)


def same_message(data, msg):
    """``data`` holds ``msg`` (rclpy reads it back equal, field by field) and is byte for byte
    what rosbags writes for it."""
    typename = type(msg).__module__.split('.')[0] + '/msg/' + type(msg).__name__
    canonical = ROSBAGS.serialize_cdr(ROSBAGS.deserialize_cdr(data, typename), typename)
    return deserialize_message(data, type(msg)) == msg and bytes(canonical) == data


def stamp(sec=1797466649, nanosec=123456789):
    msg = Odometry().header.stamp
    msg.sec, msg.nanosec = sec, nanosec
    return msg


# Names of every length modulo 8: the doubles after them move by the strings' padding.
NAMES = ['r', 'r2', 'abc', 'lead', 'leade', 'leader', 'robot_7', 'follower', 'follower_12']


@pytest.mark.parametrize('name', NAMES)
@pytest.mark.parametrize('frame', ['world', 'map', 'odom_abc'])
@pytest.mark.parametrize('with_covariance', [False, True])
def test_odometry_to_cdr_writes_make_odometry(name, frame, with_covariance):
    rng = np.random.default_rng(len(name) + 10 * len(frame))
    pose, velocity = rng.normal(size=3), rng.normal(size=3)
    covariance = rng.normal(size=(3, 3)) if with_covariance else None
    assert same_message(odometry_to_cdr(stamp(), name, pose, velocity, covariance,
                                        frame_id=frame),
                        make_odometry(stamp(), name, pose, velocity, covariance, frame_id=frame))


@pytest.mark.parametrize('frame', NAMES + ['world', 'follower_12/base_link'])
def test_twist_stamped_both_ways(frame):
    velocity = (0.25, -1.5, 0.125)
    msg = make_twist_stamped(stamp(), velocity)
    msg.header.frame_id = frame
    assert same_message(twist_stamped_to_cdr(stamp(), velocity, frame), msg)
    data = serialize_message(msg)
    view = twist_stamped_from_cdr(data)
    back = deserialize_message(data, TwistStamped)
    assert (view.header.stamp.sec, view.header.stamp.nanosec, view.header.frame_id) \
        == (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id)
    assert (view.twist.linear.x, view.twist.linear.y, view.twist.linear.z,
            view.twist.angular.x, view.twist.angular.y, view.twist.angular.z) \
        == (0.25, -1.5, 0.0, 0.0, 0.0, 0.125)


def test_wheel_state_to_cdr_writes_make_wheel_state():
    angles, speeds = np.array([0.5, -1.0, 2.0, 3.5]), np.array([10.0, -10.0, 0.0, 1e-3])
    assert same_message(wheel_state_to_cdr(stamp(), angles, speeds),
                        make_wheel_state(stamp(), angles, speeds))


@pytest.mark.parametrize('extra', [{}, {'plant_gain': [1.1, 0.9, 1.0]},
                                   {'plant_gain': [1.1, 0.9, 1.0], 'lead': [0.01, 0.0, 0.02]}])
def test_gains_both_ways(extra):
    gains = ([1.0, 2.0, 3.0], [0.1, 0.2, 0.3], [0.01, 0.02, 0.03])
    msg = make_gains_message(*gains, **extra)
    assert same_message(gains_to_cdr(msg.data), msg)
    data = serialize_message(msg)
    assert float64_array_from_cdr(data).data \
        == tuple(deserialize_message(data, Float64MultiArray).data)


def test_an_array_of_a_layout_read_before_is_read_alike(monkeypatch):
    # After one message the values of the next of that length and layout are read with one
    # call; a message of the same length with other layout bytes is read field by field.
    from omni_robot import messages
    monkeypatch.setattr(messages, '_ARRAY_LAYOUTS', {})
    first = serialize_message(make_gains_message([1.0] * 3, [0.5] * 3, [0.25] * 3))
    second = serialize_message(make_gains_message([2.0] * 3, [0.1] * 3, [0.0, 0.2, 0.3]))
    assert float64_array_from_cdr(first).data == (1.0,) * 3 + (0.5,) * 3 + (0.25,) * 3
    assert list(messages._ARRAY_LAYOUTS) == [len(first)]
    assert float64_array_from_cdr(second).data == \
        tuple(deserialize_message(second, Float64MultiArray).data)
    relabelled = Float64MultiArray(data=[3.0] * 9)
    relabelled.layout.dim = make_gains_message([1.0] * 3, [0.5] * 3, [0.25] * 3).layout.dim
    relabelled.layout.dim[0].label = 'gaiN'  # as long as 'gain': the same length
    other = serialize_message(relabelled)
    assert len(other) == len(first) and float64_array_from_cdr(other).data == (3.0,) * 9
    with pytest.raises(MessageRejected, match='malformed: truncated'):
        float64_array_from_cdr(second[:-8])


@pytest.mark.parametrize('values', [[], [1.0], [math.pi, -2.0, 1e300]])
def test_float64_array_without_layout(values):
    assert same_message(float64_array_to_cdr(values), Float64MultiArray(data=values))
    data = serialize_message(Float64MultiArray(data=values))
    assert float64_array_from_cdr(data).data == tuple(values)


def test_reader_reads_big_endian_too():
    data = b'\x00\x00\x00\x00' + (7).to_bytes(4, 'big') + bytes(4) \
        + np.array([2.5]).astype('>f8').tobytes()
    reader = CdrReader(data)
    assert reader.uint32() == 7 and reader.doubles(1) == (2.5,)


def test_writer_pads_from_the_end_of_the_header():
    # uint32 at 0, then a double at 8 (4 bytes of padding), counted after the 4-byte header.
    data = CdrWriter().uint32(1).doubles([1.0]).to_bytes()
    assert data == b'\x00\x01\x00\x00' + b'\x01\x00\x00\x00' + bytes(4) \
        + np.array([1.0]).tobytes()


@pytest.mark.parametrize('data, why', [
    (b'\x00\x05\x00\x00', 'not a CDR message'),
    (b'\x00\x01\x00\x00\x01\x00', 'truncated at byte 4'),
    (b'\x00\x01\x00\x00' + (5000).to_bytes(4, 'little') + bytes(8), '5000 values'),
])
def test_reader_refuses_what_is_not_there(data, why):
    with pytest.raises(CdrError, match=why):
        reader = CdrReader(data)
        reader.double_sequence(1024)


@pytest.mark.parametrize('data, why', [
    (b'', 'not a CDR message'),
    (serialize_message(make_gains_message([1.0] * 3, [0.0] * 3, [0.0] * 3))[:-4],
     'truncated at byte'),
    (b'\x00\x01\x00\x00' + (99).to_bytes(4, 'little'), '99 layout dimensions'),
    (b'\x00\x01\x00\x00' + bytes(4) + bytes(4) + (2000).to_bytes(4, 'little'),
     'a sequence of 2000 values'),
])
def test_malformed_arrays_are_rejected(data, why):
    with pytest.raises(MessageRejected, match=f'malformed: {why}'):
        float64_array_from_cdr(data)


def test_malformed_twist_is_rejected():
    data = serialize_message(make_twist_stamped(stamp(), (1.0, 2.0, 3.0)))
    with pytest.raises(MessageRejected, match='malformed: truncated at byte'):
        twist_stamped_from_cdr(data[:-1])
