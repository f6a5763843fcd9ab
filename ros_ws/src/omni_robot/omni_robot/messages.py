"""Conversions between core arrays and ROS messages, with input validation.

Thin layer: imports message types but never rclpy's node machinery, so it is
tested without ``rclpy.init``. Every incoming message goes through a
``*_from_*`` function that raises :class:`MessageRejected` with a short reason
instead of returning a value that could reach a robot.
"""

from collections import namedtuple
import functools
import math
import struct

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from omni_robot.cdr import LITTLE_ENDIAN_HEADER, CdrError, CdrReader, CdrWriter
from omni_robot.controller import (MAX_LEAD, GainError, gains_within_limits, validate_gains,
                                   validate_lead)
from omni_robot.kinematics import world_to_body, wrap_angle

WORLD_FRAME = 'world'
#: Frames an Odometry twist may be in: ``'body'`` (``child_frame_id``, as nav_msgs defines it
#: and as every Odometry of this project is written) and ``'world'`` (bags recorded before
#: 2026-12-15, whose Odometry channels carry no ``twist_frame`` metadata).
TWIST_FRAMES = ('body', 'world')


class MessageRejected(ValueError):
    """An incoming message failed validation; ``reason`` is a short category name."""

    def __init__(self, reason, detail):
        super().__init__(f'{reason}: {detail}')
        self.reason = reason


# The nodes of what the readers below return: a message's fields by their names, read-only
# (a hub hands one to several nodes). Named tuples: built at a third of a namespace's cost.
_Time = namedtuple('Time', 'sec nanosec')
_Header = namedtuple('Header', 'stamp frame_id')
_Vector3 = namedtuple('Vector3', 'x y z')
_Quaternion = namedtuple('Quaternion', 'x y z w')
_Pose = namedtuple('Pose', 'position orientation')
_PoseWithCovariance = namedtuple('PoseWithCovariance', 'pose covariance')
_Twist = namedtuple('Twist', 'linear angular')
_TwistWithCovariance = namedtuple('TwistWithCovariance', 'twist covariance')


class _Odometry(namedtuple('Odometry', 'header child_frame_id values')):
    """An Odometry read from bytes: its header, ``child_frame_id`` and its 85 doubles in
    their order (pose, pose covariance, twist, twist covariance), with ``pose`` and ``twist``
    built when they are read: building them had been half of the read (10 of 19 us,
    2026-12-21), and a reader that validates the message reads the doubles
    (:func:`pose_velocity_from_odometry`, :func:`position_sigma_from_odometry`)."""

    __slots__ = ()

    @property
    def pose(self):
        v = self.values
        return _PoseWithCovariance(_Pose(_Vector3(*v[0:3]), _Quaternion(*v[3:7])), v[7:43])

    @property
    def twist(self):
        v = self.values
        return _TwistWithCovariance(_Twist(_Vector3(*v[43:46]), _Vector3(*v[46:49])),
                                    v[49:85])


_TwistStamped = namedtuple('TwistStamped', 'header twist')
_Float64Array = namedtuple('Float64MultiArray', 'data')


def yaw_to_quaternion(yaw):
    """Quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` about z."""
    half = 0.5 * yaw
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(x, y, z, w):
    """Yaw (rotation about z) of the quaternion ``(x, y, z, w)``, wrapped to (-pi, pi]."""
    return wrap_angle(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def stamp_to_seconds(stamp):
    """``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def stamp_ns(stamp):
    """``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_from_ns(nanoseconds):
    """The ``builtin_interfaces/Time`` of a time in integer nanoseconds, as the ``*_to_cdr``
    writers read it (``sec``, ``nanosec``; what rclpy's ``Time.to_msg`` gives, without
    building a message object)."""
    return _Time(*divmod(nanoseconds, 1_000_000_000))


def clock_origin_ns(msg):
    """The time (ns) a latched clock message (``std_msgs/Header``, the trajectory's t = 0)
    carries, or None for a stamp that is no time (<= 0)."""
    origin_ns = stamp_ns(msg.stamp)
    return origin_ns if origin_ns > 0 else None


def fill_odometry(msg, stamp, child_frame_id, pose, velocity, covariance=None,
                  frame_id=WORLD_FRAME):
    """Fill an Odometry message with a planar pose and a velocity given in the world frame,
    written as nav_msgs defines it: the twist in the body frame (``child_frame_id``).

    Parameters
    ----------
    msg : nav_msgs.msg.Odometry
    stamp : builtin_interfaces.msg.Time
    child_frame_id : str
    pose : array_like, shape (3,)
        ``(x, y, theta)``.
    velocity : array_like, shape (3,)
        World-frame ``(x_dot, y_dot, theta_dot)``.
    covariance : array_like, shape (3, 3), optional
        Pose covariance of ``(x, y, theta)``, written to the (x, y, yaw) entries
        of the 6x6 row-major covariance.
    frame_id : str
        ``header.frame_id``, the frame of the pose (and of the world-frame velocity).

    Returns
    -------
    nav_msgs.msg.Odometry
        ``msg`` itself.
    """
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x = float(pose[0])
    msg.pose.pose.position.y = float(pose[1])
    msg.pose.pose.position.z = 0.0
    qx, qy, qz, qw = yaw_to_quaternion(float(pose[2]))
    orientation = msg.pose.pose.orientation
    orientation.x, orientation.y, orientation.z, orientation.w = qx, qy, qz, qw
    body = world_to_body(float(pose[2]), velocity)
    msg.twist.twist.linear.x = float(body[0])
    msg.twist.twist.linear.y = float(body[1])
    msg.twist.twist.linear.z = 0.0
    msg.twist.twist.angular.z = float(body[2])
    if covariance is not None:
        msg.pose.covariance = pose_covariance_6x6(covariance)
    return msg


#: The (x, y, yaw) rows and columns of a 6x6 pose covariance (x, y, z, roll, pitch, yaw).
_PLANAR_INDEX = (0, 1, 5)
#: Where the entries of a row-major 3x3 ``(x, y, theta)`` covariance go in the 6x6 one.
_PLANAR_ENTRIES = tuple(6 * i + j for i in _PLANAR_INDEX for j in _PLANAR_INDEX)
_ZERO_COVARIANCE = (0.0,) * 36


def pose_covariance_6x6(covariance):
    """The 36 row-major entries of a 6x6 pose covariance holding the 3x3 covariance of
    ``(x, y, theta)`` in its (x, y, yaw) entries, zeros elsewhere."""
    values = np.asarray(covariance, dtype=float)
    if values.shape != (3, 3):
        raise ValueError(f'a pose covariance must be 3x3, got shape {values.shape}')
    full = [0.0] * 36
    for entry, value in zip(_PLANAR_ENTRIES, values.ravel().tolist()):
        full[entry] = value
    return full


def _floats(values):
    """The entries of a vector as Python floats (an array's ``tolist``: a generator of
    ``float`` costs more, and every robot writes three messages a tick)."""
    if type(values) is np.ndarray and values.dtype == np.float64:
        return values.tolist()
    return [float(v) for v in values]


def odometry_to_cdr(stamp, child_frame_id, pose, velocity, covariance=None,
                    frame_id=WORLD_FRAME):
    """The serialized :func:`make_odometry` message, written without building it: what a node
    publishes every tick (rclpy's conversion of the message costs twice the publish itself,
    :mod:`omni_robot.cdr`)."""
    x, y, theta = _floats(pose)
    _, _, qz, qw = yaw_to_quaternion(theta)
    # world_to_body's rotation, in floats (every robot writes two of these a tick).
    vx, vy, rate = _floats(velocity)
    c, s = math.cos(theta), math.sin(theta)
    pose_covariance = _ZERO_COVARIANCE if covariance is None else \
        pose_covariance_6x6(covariance)
    return b''.join((
        LITTLE_ENDIAN_HEADER, _STAMP.pack(stamp.sec, stamp.nanosec),
        _odometry_frames(frame_id, child_frame_id),
        _ODOMETRY_VALUES.pack(x, y, 0.0, 0.0, 0.0, qz, qw, *pose_covariance,
                              c * vx + s * vy, -s * vx + c * vy, 0.0, 0.0, 0.0, rate,
                              *_ZERO_COVARIANCE)))


_STAMP = struct.Struct('<iI')
_ODOMETRY_VALUES = struct.Struct('<85d')


@functools.lru_cache(maxsize=256)
def _odometry_frames(frame_id, child_frame_id):
    """The bytes of an Odometry between its stamp and its doubles: both frames and the
    padding after them (the same for every message of a publisher)."""
    stamp = _Time(0, 0)
    return CdrWriter().stamp(stamp).string(frame_id).string(child_frame_id).doubles([0.0]) \
        .to_bytes()[4 + 8:-8]


def make_odometry(stamp, child_frame_id, pose, velocity, covariance=None,
                  frame_id=WORLD_FRAME):
    """New Odometry message, see :func:`fill_odometry`."""
    return fill_odometry(Odometry(), stamp, child_frame_id, pose, velocity, covariance,
                         frame_id)


def pose_velocity_from_odometry(msg, position_limit=1e3, speed_limit=1e2, rate_limit=1e2,
                                twist_frame='body', frame_id=WORLD_FRAME):
    """Validated planar pose and world-frame velocity from an Odometry message.

    Parameters
    ----------
    msg : nav_msgs.msg.Odometry
    position_limit : float
        Largest accepted ``|x|``, ``|y|`` in m.
    speed_limit : float
        Largest accepted linear speed in m/s.
    rate_limit : float
        Largest accepted ``|theta_dot|`` in rad/s.
    twist_frame : str
        Frame of the message's twist, one of :data:`TWIST_FRAMES` (``'body'``: rotated to
        the world frame by the message's heading).
    frame_id : str
        The ``header.frame_id`` accepted.

    Returns
    -------
    tuple of numpy.ndarray
        ``(pose, velocity)``, each shape (3,).

    Raises
    ------
    MessageRejected
        ``wrong_frame``, ``non_finite``, ``bad_quaternion`` or ``out_of_range``.
    """
    if msg.header.frame_id != frame_id:
        raise MessageRejected('wrong_frame',
                              f'frame_id {msg.header.frame_id!r} is not {frame_id!r}')
    if type(msg) is _Odometry:  # read from bytes: the doubles, without the message's tree
        v = msg.values
        x, y, qx, qy, qz, qw, vx, vy, rate = (
            v[0], v[1], v[3], v[4], v[5], v[6], v[43], v[44], v[48])
    else:
        p = msg.pose.pose.position
        q = msg.pose.pose.orientation
        t = msg.twist.twist
        x, y, qx, qy, qz, qw = p.x, p.y, q.x, q.y, q.z, q.w
        vx, vy, rate = t.linear.x, t.linear.y, t.angular.z
    # Every message of every robot passes here: one sum stands for nine checks (a NaN or an
    # infinity makes it one), looked at value by value only when it is not finite.
    if not math.isfinite(x + y + qx + qy + qz + qw + vx + vy + rate) and not all(
            math.isfinite(v) for v in (x, y, qx, qy, qz, qw, vx, vy, rate)):
        raise MessageRejected('non_finite', 'pose or twist has a NaN or infinity')
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if abs(norm - 1.0) > 1e-3:
        raise MessageRejected('bad_quaternion', f'orientation norm {norm:.6g} is not 1')
    if max(abs(x), abs(y)) > position_limit:
        raise MessageRejected('out_of_range', f'position ({x:.6g}, {y:.6g}) beyond '
                              f'{position_limit:g} m')
    speed = math.hypot(vx, vy)
    if speed > speed_limit or abs(rate) > rate_limit:
        raise MessageRejected('out_of_range', f'velocity ({speed:.6g} m/s, '
                              f'{rate:.6g} rad/s) beyond limits')
    yaw = quaternion_to_yaw(qx, qy, qz, qw)
    if twist_frame == 'body':
        # body_to_world's rotation, in floats.
        c, s = math.cos(-yaw), math.sin(-yaw)
        vx, vy = c * vx + s * vy, -s * vx + c * vy
    elif twist_frame != 'world':
        raise ValueError(f'twist_frame must be one of {TWIST_FRAMES}, got {twist_frame!r}')
    return np.array([x, y, yaw]), np.array([vx, vy, rate])


#: An Odometry's ``child_frame_id`` this long or longer is refused (a robot name is short).
MAX_NAME_BYTES = 256


def _reading(decode):
    """``decode(data)`` with what the :class:`~omni_robot.cdr.CdrReader` refuses raised as
    ``malformed`` (a ``try``, not a context manager: a reader runs for every message)."""
    @functools.wraps(decode)
    def read(data):
        try:
            return decode(data)
        except CdrError as error:
            raise MessageRejected('malformed', str(error)) from None
    return read


def _header(reader):
    """The ``std_msgs/Header`` at the reader's position, as a named tuple."""
    return _Header(_Time(*reader.stamp()), reader.string(MAX_NAME_BYTES))


@_reading
def child_frame_id_from_cdr(data):
    """``child_frame_id`` of a serialized ``nav_msgs/Odometry`` without deserializing it.

    The CDR layout (:mod:`omni_robot.cdr`): ``header.stamp`` (two 4-byte integers), then
    ``header.frame_id`` and ``child_frame_id`` as strings. A subscriber of the shared broadcast
    reads the sender's name this way and converts only the messages it uses (converting all of
    them costs N^2 per second in a formation).

    Raises
    ------
    MessageRejected
        ``malformed`` for bytes that are not such a message.
    """
    reader = CdrReader(data)
    reader.stamp()
    reader.string(MAX_NAME_BYTES)  # header.frame_id
    return reader.string(MAX_NAME_BYTES)


#: The doubles after ``child_frame_id``: pose (3 + 4), its covariance (36), twist (3 + 3),
#: its covariance (36).
_ODOMETRY_DOUBLES = 85


@_reading
def odometry_from_cdr(data):
    """A serialized ``nav_msgs/Odometry`` read with one ``struct`` call: every field, as a
    tree of named tuples with the message's attribute names (``msg.pose.pose.position.x``,
    ``msg.header.stamp.sec``, ``msg.pose.covariance`` a tuple of 36; ``pose`` and ``twist``
    built when read, see :class:`_Odometry`), about seven times cheaper than
    ``rclpy.serialization.deserialize_message`` (what the broadcast hub hands its nodes; equal
    to it field by field, ``test_messages.py``).

    Raises
    ------
    MessageRejected
        ``malformed`` for bytes that are not such a message.
    """
    reader = CdrReader(data)
    header = _header(reader)
    child_frame_id = reader.string(MAX_NAME_BYTES)
    return _Odometry(header, child_frame_id, reader.doubles(_ODOMETRY_DOUBLES))


@_reading
def twist_stamped_from_cdr(data):
    """A serialized ``geometry_msgs/TwistStamped`` as a tree of named tuples with the message's
    attribute names (see :func:`odometry_from_cdr`).

    Raises
    ------
    MessageRejected
        ``malformed`` for bytes that are not such a message.
    """
    reader = CdrReader(data)
    header = _header(reader)
    v = reader.doubles(6)
    return _TwistStamped(header, _Twist(_Vector3(*v[0:3]), _Vector3(*v[3:6])))


#: Largest ``std_msgs/Float64MultiArray`` read from bytes (a gains message has 15 values in
#: two dimensions).
MAX_ARRAY_VALUES = 1024
MAX_ARRAY_DIMENSIONS = 8


@_reading
def float64_array_from_cdr(data):
    """The ``data`` of a serialized ``std_msgs/Float64MultiArray`` (its layout skipped), as a
    named tuple with ``data`` a tuple, what :func:`gains_from_message` reads.

    Raises
    ------
    MessageRejected
        ``malformed`` for bytes that are not such a message, or more than
        :data:`MAX_ARRAY_VALUES` values.
    """
    data = data if isinstance(data, bytes) else bytes(data)
    known = _ARRAY_LAYOUTS.get(len(data))
    if known is not None and data.startswith(known[0]):
        prefix, values = known
        return _Float64Array(values.unpack_from(data, len(prefix)))
    reader = CdrReader(data)
    dimensions = reader.uint32()
    if dimensions > MAX_ARRAY_DIMENSIONS:
        raise CdrError(f'{dimensions} layout dimensions (at most {MAX_ARRAY_DIMENSIONS})')
    for _ in range(dimensions):
        reader.string(MAX_NAME_BYTES)  # label
        reader.unpack('II', 4)  # size, stride
    reader.uint32()  # data_offset
    values = reader.double_sequence(MAX_ARRAY_VALUES)
    if values and len(_ARRAY_LAYOUTS) < MAX_ARRAY_LAYOUTS:
        start = reader.offset - 8 * len(values)
        _ARRAY_LAYOUTS[len(data)] = (reader.data[:start],
                                     struct.Struct(f'{reader.order}{len(values)}d'))
    return _Float64Array(values)


#: ``len(bytes) -> (the bytes before the values, their struct)`` of arrays read so far: a
#: message of that length that starts with the same bytes has the same layout, and its values
#: are read with one call (a robot reads a gains message of one layout every tick).
_ARRAY_LAYOUTS = {}
MAX_ARRAY_LAYOUTS = 16


def validated_odometry(msg):
    """``(pose, velocity, position_sigma)`` of an Odometry message with the default limits
    (:func:`pose_velocity_from_odometry`, :func:`position_sigma_from_odometry`).

    Raises
    ------
    MessageRejected
        As those functions do.
    """
    pose, velocity = pose_velocity_from_odometry(msg)
    return pose, velocity, position_sigma_from_odometry(msg)


def raw_callback(decode, callback, reject):
    """The callback of a ``raw=True`` subscription: ``callback(decode(data))``, or
    ``reject(error)`` for bytes that ``decode`` refuses (a :class:`MessageRejected`).

    With :func:`odometry_from_cdr`, :func:`twist_stamped_from_cdr` or
    :func:`float64_array_from_cdr` a node reads what it takes every tick without rclpy's
    conversion to a message object, which costs several times the decoding
    (:mod:`omni_robot.cdr`); ``callback`` gets the same attributes.
    """
    def on_bytes(data):
        try:
            msg = decode(data)
        except MessageRejected as error:
            reject(error)
            return
        callback(msg)
    return on_bytes


def position_sigma_from_odometry(msg):
    """Position standard deviation (m) of an Odometry message: the square root of the larger
    of its x and y pose variances (0 for an all-zero covariance).

    Raises
    ------
    MessageRejected
        ``bad_covariance`` for a NaN, infinite or negative variance.
    """
    if type(msg) is _Odometry:  # the pose covariance is values[7:43]
        variances = (msg.values[7], msg.values[14])
    else:
        variances = (msg.pose.covariance[0], msg.pose.covariance[7])
    if not all(math.isfinite(v) and v >= 0.0 for v in variances):
        raise MessageRejected('bad_covariance', 'position variance is negative or not finite')
    return math.sqrt(max(variances))


def make_gains_message(kp, ki, kd, plant_gain=None, lead=None):
    """Float64MultiArray of the 9 gains ``[kxp kyp kthp kxi kyi kthi kxd kyd kthd]``, followed
    by the identified plant gain ``[gx gy gth]`` (12 values) when ``plant_gain`` is given, and
    by the feedforward lead ``[tx ty tth]`` in s (15 values) when ``lead`` is given (the plant
    gain then defaults to 1)."""
    blocks = [kp, ki, kd]
    if plant_gain is not None or lead is not None:
        blocks.append(np.ones(3) if plant_gain is None else plant_gain)
    if lead is not None:
        blocks.append(lead)
    msg = Float64MultiArray()
    msg.data = [float(v) for v in np.concatenate(blocks)]
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                      for label, size, stride in _gains_dimensions(len(msg.data))]
    return msg


def _gains_dimensions(count):
    """The layout of a gains message of ``count`` values: blocks of the three axes."""
    return ('gain', count // 3, count), ('axis', 3, 3)


def gains_to_cdr(values):
    """The serialized gains message of ``values`` (9, 12 or 15, in the order of
    :func:`make_gains_message`), written directly."""
    values = np.asarray(values, dtype=float).tolist()
    return float64_array_to_cdr(values, _gains_dimensions(len(values)))


def float64_array_to_cdr(values, dimensions=()):
    """A serialized ``std_msgs/Float64MultiArray`` of ``values`` with the layout's
    ``(label, size, stride)`` dimensions (``data_offset`` 0): the bytes before the values are
    the same for every message of one layout and size, and written once."""
    values = list(values)
    prefix = _float64_array_prefix(tuple(map(tuple, dimensions)), len(values))
    return prefix + _compiled_doubles(len(values)).pack(*values)


@functools.lru_cache(maxsize=64)
def _float64_array_prefix(dimensions, count):
    """The bytes of a Float64MultiArray up to its ``count`` values (the layout, the count and
    the padding before the first value)."""
    writer = CdrWriter().uint32(len(dimensions))
    for label, size, stride in dimensions:
        writer.string(label).uint32(size).uint32(stride)
    writer.uint32(0).uint32(count)
    if count:
        writer.pad_to(8)
    return writer.to_bytes()


@functools.lru_cache(maxsize=64)
def _compiled_doubles(count):
    return struct.Struct(f'<{count}d')


#: Range of an identified plant gain accepted on a gains message.
PLANT_GAIN_RANGE = (0.1, 10.0)


def gains_from_message(msg, max_gain, max_kd=0.9, default_lead=(0.0, 0.0, 0.0)):
    """Validated ``(kp, ki, kd, plant_gain, lead)`` from a gains message.

    ``max_kd`` guards stability: with eq. 17's backward-difference derivative the
    discrete loop has a pole on the unit circle at ``kd = 1`` (docs/ALGORITHMS.md).
    A 9-value message carries no plant gain (it is 1, the nominal robot) and no lead
    (``default_lead``: the receiver's own); a 12-value one ends with the plant gain; a 15-value
    one with the plant gain and the lead.

    Raises
    ------
    MessageRejected
        ``bad_length``, ``non_finite`` or ``out_of_range`` (kp <= 0, ki or kd < 0,
        any gain above ``max_gain``, kd above ``max_kd``, a plant gain outside
        :data:`PLANT_GAIN_RANGE`, or a lead outside ``[0, MAX_LEAD]``).
    """
    accepted = _accepted_gains(msg.data, max_gain, max_kd)
    if accepted is not None:
        kp, ki, kd, plant_gain, lead = (None if block is None else np.array(block)
                                        for block in accepted)
        return (kp, ki, kd, np.ones(3) if plant_gain is None else plant_gain,
                np.array(default_lead, float) if lead is None else lead)
    data = np.asarray(msg.data, dtype=float)
    if data.shape not in ((9,), (12,), (15,)):
        raise MessageRejected('bad_length', f'expected 9, 12 or 15 gains, got {data.size}')
    if not np.all(np.isfinite(data)):
        raise MessageRejected('non_finite', 'a gain is NaN or infinite')
    try:
        kp, ki, kd = validate_gains(data[:3], data[3:6], data[6:9], max_gain, max_kd)
        lead = validate_lead(data[12:15]) if data.size == 15 else np.array(default_lead, float)
    except GainError as error:
        raise MessageRejected('out_of_range', str(error)) from None
    plant_gain = data[9:12] if data.size >= 12 else np.ones(3)
    low, high = PLANT_GAIN_RANGE
    if np.any(plant_gain < low) or np.any(plant_gain > high):
        raise MessageRejected('out_of_range', f'plant gain {plant_gain.tolist()} outside '
                                              f'[{low:g}, {high:g}]')
    return kp, ki, kd, plant_gain, lead


def _accepted_gains(data, max_gain, max_kd):
    """The five blocks of a gains message (lists, None where it has none) if every value
    passes :func:`gains_from_message`'s rules, else None (that function then says which rule
    failed). Floats, in one pass: a robot takes a gains message every tick (54 us with arrays
    against 16 in a tight loop, 2026-12-21); a NaN fails every comparison."""
    count = len(data)
    if count not in (9, 12, 15):
        return None
    values = [float(v) for v in data]
    low, high = PLANT_GAIN_RANGE
    blocks = [values[i:i + 3] for i in range(0, count, 3)] + [None] * ((15 - count) // 3)
    kp, ki, kd, plant_gain, lead = blocks
    if gains_within_limits(kp, ki, kd, max_gain, max_kd) \
            and (plant_gain is None or all(low <= v <= high for v in plant_gain)) \
            and (lead is None or all(0.0 <= v <= MAX_LEAD for v in lead)):
        return blocks
    return None


def make_twist_stamped(stamp, velocity):
    """TwistStamped in the world frame from ``(x_dot, y_dot, theta_dot)``."""
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    msg.twist.linear.x = float(velocity[0])
    msg.twist.linear.y = float(velocity[1])
    msg.twist.angular.z = float(velocity[2])
    return msg


def twist_stamped_to_cdr(stamp, velocity, frame_id=WORLD_FRAME):
    """The serialized :func:`make_twist_stamped` message (``frame_id`` as in
    :func:`make_body_twist_stamped`), written directly."""
    vx, vy, rate = _floats(velocity)
    return b''.join((LITTLE_ENDIAN_HEADER, _STAMP.pack(stamp.sec, stamp.nanosec),
                     _twist_frame(frame_id), _TWIST_VALUES.pack(vx, vy, 0.0, 0.0, 0.0, rate)))


_TWIST_VALUES = struct.Struct('<6d')


@functools.lru_cache(maxsize=256)
def _twist_frame(frame_id):
    """The bytes of a TwistStamped between its stamp and its doubles (the frame and the
    padding after it: the same for every message of a publisher)."""
    return CdrWriter().stamp(_Time(0, 0)).string(frame_id).doubles([0.0]).to_bytes()[4 + 8:-8]


def make_body_twist_stamped(stamp, frame_id, body_velocity):
    """TwistStamped in a robot's body frame (``frame_id``, e.g. ``leader/base_link``) from
    ``(v_x, v_y, omega)``: what an omni base's ``cmd_vel`` takes."""
    msg = make_twist_stamped(stamp, body_velocity)
    msg.header.frame_id = frame_id
    return msg


def body_twist_from_message(msg, frame_id):
    """Validated body-frame ``(v_x, v_y, omega)`` of a ``cmd_vel`` TwistStamped (the other
    three components are ignored, as omni_wheel_drive_controller does).

    Raises
    ------
    MessageRejected
        ``wrong_frame`` (``header.frame_id`` is not ``frame_id``) or ``non_finite``.
    """
    if msg.header.frame_id != frame_id:
        raise MessageRejected('wrong_frame',
                              f'frame_id {msg.header.frame_id!r} is not {frame_id!r}')
    t = msg.twist
    values = (t.linear.x, t.linear.y, t.angular.z)
    if not all(math.isfinite(v) for v in values):
        raise MessageRejected('non_finite', 'twist has a NaN or infinity')
    return np.array(values, dtype=float)


#: Joint names of the four wheels in ``/<robot>/wheel_speeds``.
WHEEL_NAMES = ['wheel_1', 'wheel_2', 'wheel_3', 'wheel_4']


def make_wheel_state(stamp, angles, speeds):
    """``sensor_msgs/JointState`` of the four wheels: integrated angles (rad) and speeds
    (rad/s)."""
    msg = JointState(name=WHEEL_NAMES, position=np.asarray(angles, dtype=float).tolist(),
                     velocity=np.asarray(speeds, dtype=float).tolist())
    msg.header.stamp = stamp
    return msg


def wheel_state_to_cdr(stamp, angles, speeds):
    """The serialized :func:`make_wheel_state` message, written directly."""
    return (CdrWriter().stamp(stamp).string('').string_sequence(WHEEL_NAMES)
            .double_sequence([float(v) for v in angles])
            .double_sequence([float(v) for v in speeds]).double_sequence(())
            .to_bytes())
