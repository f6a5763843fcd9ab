"""Kinematics of the four-wheel Swedish omnidirectional robot (paper eq. 12-14).

Pure core: numpy only. Every function broadcasts over leading batch dimensions,
so the same code serves one robot (``theta`` a scalar) and a whole GA
population (``theta`` of shape ``(n,)``).

Wheel order and signs are the paper's: row ``i`` of ``T(theta)`` belongs to
wheel ``i`` (``wheel_1`` .. ``wheel_4``).
"""

from dataclasses import dataclass
import math

import numpy as np


class GeometryError(ValueError):
    """Raised when robot geometry parameters are not physical."""


@dataclass(frozen=True)
class OmniGeometry:
    """Geometry of the omni robot.

    Parameters
    ----------
    wheel_radius : float
        Swedish wheel radius ``r`` in m (paper: 0.0508 m).
    half_length : float
        Distance ``L`` from a wheel centre to the robot's centre in m (paper: 0.25 m).
    delta : float
        Wheel mounting angle ``delta`` in rad (paper: pi/4).
    """

    wheel_radius: float = 0.0508
    half_length: float = 0.25
    delta: float = math.pi / 4.0

    def __post_init__(self):
        for name in ('wheel_radius', 'half_length'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise GeometryError(f'{name} must be finite and > 0, got {value!r}')
        if not math.isfinite(self.delta):
            raise GeometryError(f'delta must be finite, got {self.delta!r}')


def wrap_angle(angle):
    """Wrap angles to the interval (-pi, pi].

    Parameters
    ----------
    angle : float or array_like
        Angle(s) in rad.

    Returns
    -------
    numpy.ndarray or float
        The same angle(s) wrapped to (-pi, pi].
    """
    if isinstance(angle, np.ndarray) and angle.ndim == 0:
        angle = float(angle)  # one robot's heading (error[..., 2] of a single pose)
    if isinstance(angle, (float, int)):  # the per-message path: math, not numpy
        return math.pi - (math.pi - angle) % (2.0 * math.pi)
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)
    return wrapped if wrapped.ndim else float(wrapped)


def wheel_matrix(theta, geometry=OmniGeometry()):
    """Return ``T(theta)`` of eq. 12, mapping world velocity to wheel linear speeds.

    Rows are ``(-sin(d+th), cos(d+th), L)``, ``(-cos(d+th), -sin(d+th), L)``,
    ``(sin(d+th), -cos(d+th), L)``, ``(cos(d+th), sin(d+th), L)``.

    Parameters
    ----------
    theta : float or array_like, shape (...)
        Robot heading(s) in rad.
    geometry : OmniGeometry
        Robot geometry (``delta`` and ``L`` are used).

    Returns
    -------
    numpy.ndarray, shape (..., 4, 3)
    """
    angle = geometry.delta + np.asarray(theta, dtype=float)
    s, c = np.sin(angle), np.cos(angle)
    matrix = np.empty(angle.shape + (4, 3))
    matrix[..., 0, 0], matrix[..., 0, 1] = -s, c
    matrix[..., 1, 0], matrix[..., 1, 1] = -c, -s
    matrix[..., 2, 0], matrix[..., 2, 1] = s, -c
    matrix[..., 3, 0], matrix[..., 3, 1] = c, s
    matrix[..., :, 2] = geometry.half_length
    return matrix


def wheel_matrix_pinv(theta, geometry=OmniGeometry()):
    """Return the left pseudo-inverse ``T#(theta)`` of eq. 13 (``T# T = I``).

    Parameters
    ----------
    theta : float or array_like, shape (...)
        Robot heading(s) in rad.
    geometry : OmniGeometry
        Robot geometry.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 4)
    """
    angle = geometry.delta + np.asarray(theta, dtype=float)
    s, c = np.sin(angle) / 2.0, np.cos(angle) / 2.0
    pinv = np.empty(angle.shape + (3, 4))
    pinv[..., 0, 0], pinv[..., 0, 1], pinv[..., 0, 2], pinv[..., 0, 3] = -s, -c, s, c
    pinv[..., 1, 0], pinv[..., 1, 1], pinv[..., 1, 2], pinv[..., 1, 3] = c, -s, -c, s
    pinv[..., 2, :] = 1.0 / (4.0 * geometry.half_length)
    return pinv


def wheel_speeds_from_velocity(theta, velocity, geometry=OmniGeometry()):
    """Wheel angular speeds ``omega = T(theta) s_dot / r`` (eq. 12).

    Parameters
    ----------
    theta : float or array_like, shape (...)
        Heading(s) in rad.
    velocity : array_like, shape (..., 3)
        World-frame velocity ``(x_dot, y_dot, theta_dot)`` in m/s and rad/s.
    geometry : OmniGeometry

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Wheel angular speeds in rad/s, paper's wheel order.
    """
    matrix = wheel_matrix(theta, geometry)
    linear = np.einsum('...ij,...j->...i', matrix, np.asarray(velocity, dtype=float))
    return linear / geometry.wheel_radius


def peak_wheel_speed(theta, velocity, geometry=OmniGeometry()):
    """``max_i |omega_i|`` of :func:`wheel_speeds_from_velocity` for one heading and velocity,
    in floats: the rows of ``T(theta)`` pair up as ``+-p + L theta_dot`` and
    ``+-q + L theta_dot``, so the peak is ``(max(|p|, |q|) + |L theta_dot|) / r``.

    Parameters
    ----------
    theta : float
        Heading in rad.
    velocity : array_like, shape (3,)
        World-frame velocity ``(x_dot, y_dot, theta_dot)``.
    geometry : OmniGeometry

    Returns
    -------
    float
        The largest wheel angular speed magnitude in rad/s.
    """
    x_dot, y_dot, theta_dot = (float(v) for v in velocity)
    angle = geometry.delta + float(theta)
    s, c = math.sin(angle), math.cos(angle)
    p, q = -s * x_dot + c * y_dot, c * x_dot + s * y_dot
    return (max(abs(p), abs(q)) + abs(geometry.half_length * theta_dot)) / geometry.wheel_radius


def velocity_from_wheel_speeds(theta, wheel_speeds, geometry=OmniGeometry()):
    """World-frame velocity ``s_dot = T#(theta) r omega`` (eq. 14).

    Parameters
    ----------
    theta : float or array_like, shape (...)
        Heading(s) in rad.
    wheel_speeds : array_like, shape (..., 4)
        Wheel angular speeds in rad/s.
    geometry : OmniGeometry

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    pinv = wheel_matrix_pinv(theta, geometry)
    linear = geometry.wheel_radius * np.asarray(wheel_speeds, dtype=float)
    return np.einsum('...ij,...j->...i', pinv, linear)


def predict_pose(pose, velocity, horizon):
    """Constant-velocity prediction ``s + s_dot * horizon`` with the heading wrapped.

    Parameters
    ----------
    pose, velocity : array_like, shape (..., 3)
        Pose and world-frame velocity.
    horizon : float or array_like
        Prediction time in s.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    predicted = np.asarray(pose, dtype=float) + np.asarray(horizon)[..., None] * np.asarray(
        velocity, dtype=float)
    predicted[..., 2] = wrap_angle(predicted[..., 2])
    return predicted


def world_to_body(theta, velocity):
    """World-frame ``(x_dot, y_dot, theta_dot)`` expressed in the body frame at heading
    ``theta`` (``R(theta)^T`` on the linear part; the turn rate is the same in both)."""
    if isinstance(theta, (float, int)) and len(velocity) == 3 and np.ndim(velocity) == 1:
        c, s = math.cos(theta), math.sin(theta)  # one vector: math, not numpy
        vx, vy, rate = (float(v) for v in velocity)
        return np.array([c * vx + s * vy, -s * vx + c * vy, rate])
    velocity = np.asarray(velocity, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    body = velocity.copy()
    body[..., 0] = c * velocity[..., 0] + s * velocity[..., 1]
    body[..., 1] = -s * velocity[..., 0] + c * velocity[..., 1]
    return body


def body_to_world(theta, velocity):
    """Body-frame ``(v_x, v_y, omega)`` at heading ``theta`` in the world frame (``R(theta)``)."""
    return world_to_body(np.negative(theta), velocity)


def compose_pose(origin, pose):
    """``origin (+) pose``: a pose given in the frame whose world pose is ``origin``, in the
    world (a base's ``odom`` pose, its frame starting at the robot's start pose)."""
    origin, pose = np.asarray(origin, dtype=float), np.asarray(pose, dtype=float)
    position = origin[:2] + body_to_world(origin[2], np.append(pose[:2], 0.0))[:2]
    return np.array([position[0], position[1], wrap_angle(origin[2] + pose[2])])


def relative_pose(origin, pose):
    """``origin^-1 (+) pose``: the world ``pose`` in the frame whose world pose is ``origin``
    (the inverse of :func:`compose_pose`)."""
    origin, pose = np.asarray(origin, dtype=float), np.asarray(pose, dtype=float)
    offset = world_to_body(origin[2], np.append(pose[:2] - origin[:2], 0.0))
    return np.array([offset[0], offset[1], wrap_angle(pose[2] - origin[2])])
