"""PID tracking control law of eq. 17 for the omni robot.

``v = T(theta) (-K_P e - K_I int(e) - K_D de/dt + s_r_dot)`` with ``e = s - s_r``
(heading error wrapped) and diagonal positive gains. Two identified plant
properties (the tuner's feedforward correction, docs/ALGORITHMS.md) shape the
command: a feedforward lead ``tau`` (per world axis, default 0) adds
``tau s_r_ddot`` to the feedforward, so that a plant lagging its command by
``tau`` (and the zero-order hold's half step) moves with the reference; and a
plant gain ``g_hat`` (default 1: the nominal robot) divides the whole command,
``u = v_d / g_hat``, so that a plant that moves at ``g u`` moves at the desired
``v_d`` when ``g_hat = g``. The wheel angular speeds
``omega = v / r`` are limited by scaling all four wheels by the same factor, so
the direction of motion is kept when a wheel saturates. Anti-windup is
conditional integration: on a step whose output saturates, the integral is not
advanced.

Pure core (numpy only); states broadcast over a leading batch shape (the GA
simulates a population with one controller of batch shape ``(n,)``).
"""

from dataclasses import dataclass
import math
import sys

import numpy as np

from omni_robot.kinematics import OmniGeometry, wheel_speeds_from_velocity, wrap_angle
from omni_robot.plant import check_time_step


class GainError(ValueError):
    """Raised for gains that are not finite, negative, or of the wrong shape."""


@dataclass(frozen=True)
class ControlOutput:
    """One step of the control law.

    Attributes
    ----------
    velocity : numpy.ndarray, shape (..., 3)
        Commanded world-frame velocity ``u(k)`` after the wheel limit.
    expected_velocity : numpy.ndarray, shape (..., 3)
        ``g_hat u(k)``: the velocity the identified plant moves at under that command
        (what the pose filter predicts with; equal to ``velocity`` when ``g_hat = 1``).
    wheel_speeds : numpy.ndarray, shape (..., 4)
        Commanded wheel angular speeds in rad/s after the wheel limit.
    saturated : numpy.ndarray of bool, shape (...)
        Whether the wheel limit scaled the command down.
    error : numpy.ndarray, shape (..., 3)
        Tracking error ``e = s - s_r`` with the heading wrapped.
    valid : bool
        False when an input was non-finite; the command is then zero and the
        controller state is unchanged.
    """

    velocity: np.ndarray
    wheel_speeds: np.ndarray
    saturated: np.ndarray
    error: np.ndarray
    valid: bool = True
    expected_velocity: np.ndarray = None


def gains_within_limits(kp, ki, kd, max_gain=math.inf, max_kd=math.inf):
    """Whether floats ``kp``, ``ki``, ``kd`` pass :func:`validate_gains`' rules, in one pass (a
    NaN or an infinity fails): ``0 < kp``, ``0 <= ki``, ``0 <= kd``, all at most ``max_gain``,
    ``kd`` at most ``max_kd``."""
    limit = min(max_gain, sys.float_info.max)
    return all(0.0 < v <= limit for v in kp) and all(0.0 <= v <= limit for v in ki) \
        and all(0.0 <= v <= min(limit, max_kd) for v in kd)


def validate_gains(kp, ki, kd, max_gain=math.inf, max_kd=math.inf):
    """Check gains of eq. 17 and return them as float arrays: the one validator of the gain
    parameters and of the gains topic.

    Parameters
    ----------
    kp, ki, kd : array_like, shape (..., 3)
        Diagonals of ``K_P`` (must be > 0), ``K_I`` and ``K_D`` (>= 0), axis order x, y, theta.
    max_gain : float
        Largest gain accepted.
    max_kd : float
        Largest ``K_D`` accepted: with eq. 17's backward-difference derivative the discrete
        loop has a pole on the unit circle at ``kd = 1`` (docs/ALGORITHMS.md).

    Returns
    -------
    tuple of numpy.ndarray

    Raises
    ------
    GainError
        If a gain is non-finite, out of sign or above its limit, or not of trailing length 3.
    """
    arrays = [np.array(value, dtype=float) for value in (kp, ki, kd)]
    shapes = {array.shape for array in arrays}
    if len(shapes) == 1 and arrays[0].shape[-1:] == (3,):
        # Every check in one pass (a robot validates its gains every tick); a NaN or an
        # infinity fails it too, and the checks below say which rule a gain broke.
        if gains_within_limits(*(array.ravel().tolist() for array in arrays), max_gain,
                               max_kd):
            return tuple(arrays)
    for name, array in zip(('kp', 'ki', 'kd'), arrays):
        if array.shape[-1:] != (3,):
            raise GainError(f'{name} must have 3 values (x, y, theta), got shape {array.shape}')
        if not np.all(np.isfinite(array)):
            raise GainError(f'{name} must be finite, got {array.tolist()!r}')
    if not np.all(arrays[0] > 0.0):
        raise GainError(f'kp must be > 0, got {arrays[0].tolist()!r}')
    for name, array in (('ki', arrays[1]), ('kd', arrays[2])):
        if not np.all(array >= 0.0):
            raise GainError(f'{name} must be >= 0, got {array.tolist()!r}')
    for name, array in zip(('kp', 'ki', 'kd'), arrays):
        if np.any(array > max_gain):
            raise GainError(f'{name} {array.tolist()!r} exceeds max_gain {max_gain:g}')
    if np.any(arrays[2] > max_kd):
        raise GainError(f'kd {arrays[2].tolist()!r} exceeds max_kd {max_kd:g}')
    return tuple(arrays)


#: Largest feedforward lead accepted (s).
MAX_LEAD = 1.0


def validate_lead(lead, high=MAX_LEAD):
    """Check a feedforward lead ``tau`` (3 finite values in ``[0, high]`` s).

    Raises
    ------
    GainError
    """
    return _three_in_range('lead', lead, 0.0, high, f'[0, {high:g}] s')


def validate_plant_gain(plant_gain, low=0.1, high=10.0):
    """Check an identified plant gain ``g_hat`` (3 finite values in ``[low, high]``).

    Raises
    ------
    GainError
    """
    return _three_in_range('plant_gain', plant_gain, low, high, f'[{low}, {high}]')


def _three_in_range(name, value, low, high, range_text):
    """``value`` as 3 finite floats within ``[low, high]`` (``range_text`` in the message)."""
    array = np.array(value, dtype=float)
    # The common case in one pass (a robot applies new gains every tick); a NaN fails the
    # comparison too, and the checks below say which rule the value broke.
    if array.shape == (3,) and all(low <= v <= high for v in array.tolist()):
        return array
    if array.shape[-1:] != (3,) or not np.all(np.isfinite(array)):
        raise GainError(f'{name} must be 3 finite values, got {array.tolist()!r}')
    if np.any(array < low) or np.any(array > high):
        raise GainError(f'{name} must be in {range_text}, got {array.tolist()!r}')
    return array


class PidTrackingController:
    """Discrete eq. 17 controller with wheel-speed limit and anti-windup.

    Parameters
    ----------
    kp, ki, kd : array_like, shape (..., 3)
        Gains, see :func:`validate_gains`.
    geometry : OmniGeometry
        Nominal geometry used to map velocity to wheel speeds.
    max_wheel_speed : float
        Wheel angular speed limit in rad/s.
    batch_shape : tuple
        Leading shape of the states (``()`` for one robot).
    """

    def __init__(self, kp, ki, kd, geometry=OmniGeometry(), max_wheel_speed=30.0,
                 batch_shape=()):
        if not (math.isfinite(max_wheel_speed) and max_wheel_speed > 0.0):
            raise GainError(f'max_wheel_speed must be finite and > 0, got {max_wheel_speed!r}')
        self.geometry = geometry
        self.max_wheel_speed = float(max_wheel_speed)
        self.batch_shape = tuple(batch_shape)
        self.set_gains(kp, ki, kd)
        self.plant_gain = np.ones(3)
        self.lead = np.zeros(3)
        self.reset()

    def set_gains(self, kp, ki, kd):
        """Replace the gains (validated; on error the old gains stay)."""
        self.kp, self.ki, self.kd = validate_gains(kp, ki, kd)

    def set_plant_gain(self, plant_gain):
        """Replace the identified plant gain ``g_hat`` (validated; on error the old one stays)."""
        self.plant_gain = validate_plant_gain(plant_gain)

    def set_lead(self, lead):
        """Replace the feedforward lead ``tau`` in s (validated; on error the old one stays)."""
        self.lead = validate_lead(lead)

    def reset(self):
        """Forget the integral and the previous error (e.g. after a hold)."""
        self.integral = np.zeros(self.batch_shape + (3,))
        self.previous_error = np.zeros(self.batch_shape + (3,))
        self.has_previous = False

    def _command(self, error, integral, derivative, feedforward, heading):
        velocity = (-self.kp * error - self.ki * integral - self.kd * derivative
                    + feedforward) / self.plant_gain
        wheels = wheel_speeds_from_velocity(heading, velocity, self.geometry)
        peak = np.max(np.abs(wheels), axis=-1)
        scale = np.minimum(1.0, self.max_wheel_speed / np.maximum(peak, 1e-300))
        return velocity * scale[..., None], wheels * scale[..., None], scale < 1.0

    def step(self, pose, reference_pose, reference_velocity, dt, reference_acceleration=None):
        """Compute one control step.

        Parameters
        ----------
        pose : array_like, shape (..., 3)
            Current (estimated) pose ``s``.
        reference_pose : array_like, shape (..., 3)
            Desired pose ``s_r``.
        reference_velocity : array_like, shape (..., 3)
            Feedforward ``s_r_dot`` (world frame).
        dt : float
            Time since the previous step in s.
        reference_acceleration : array_like, shape (..., 3), optional
            ``s_r_ddot`` (:func:`reference_acceleration`), weighted by the lead; default 0.

        Returns
        -------
        ControlOutput
        """
        check_time_step(dt)
        pose = np.asarray(pose, dtype=float)
        reference_pose = np.asarray(reference_pose, dtype=float)
        reference_velocity = np.asarray(reference_velocity, dtype=float)
        acceleration = np.zeros(3) if reference_acceleration is None \
            else np.asarray(reference_acceleration, dtype=float)
        inputs = (pose, reference_pose, reference_velocity, acceleration)
        if not np.isfinite(np.concatenate([a.ravel() for a in inputs])).all():
            shape = np.broadcast_shapes(pose.shape, reference_pose.shape, reference_velocity.shape)
            zeros = np.zeros(shape)
            return ControlOutput(zeros, np.zeros(shape[:-1] + (4,)),
                                 np.zeros(shape[:-1], dtype=bool), zeros, valid=False,
                                 expected_velocity=zeros)
        error = pose - reference_pose
        error[..., 2] = wrap_angle(error[..., 2])
        if self.has_previous:
            derivative = (error - self.previous_error) / dt
            derivative[..., 2] = wrap_angle(error[..., 2] - self.previous_error[..., 2]) / dt
        else:
            derivative = np.zeros_like(error)
        candidate = self.integral + error * dt
        feedforward = reference_velocity + self.lead * acceleration
        velocity, wheels, saturated = self._command(
            error, candidate, derivative, feedforward, pose[..., 2])
        if np.any(saturated):
            held = np.where(saturated[..., None], self.integral, candidate)
            velocity, wheels, saturated_held = self._command(
                error, held, derivative, feedforward, pose[..., 2])
            saturated = saturated | saturated_held
            candidate = held
        self.integral = candidate
        self.previous_error = error
        self.has_previous = True
        return ControlOutput(velocity, wheels, saturated, error,
                             expected_velocity=velocity * self.plant_gain)


def reference_acceleration(previous_velocity, velocity, dt):
    """``s_r_ddot`` as the difference of two reference velocities ``dt`` apart (zero for a
    first reference, ``previous_velocity`` None); heading rates are not wrapped (they are
    rates)."""
    check_time_step(dt)
    velocity = np.asarray(velocity, dtype=float)
    if previous_velocity is None:
        return np.zeros_like(velocity)
    return (velocity - np.asarray(previous_velocity, dtype=float)) / dt


def acceleration_between_references(previous, current, max_gap_s):
    """``s_r_ddot`` of a stream of stamped references: the difference of the velocities of two
    consecutive ones over their stamps' difference, zero when there is no previous one or the
    two are not ``(0, max_gap_s]`` apart (a restart, a reordered or stale message).

    Parameters
    ----------
    previous, current : tuple or None
        ``(velocity, stamp_s)`` each (``previous`` None for the first reference).
    max_gap_s : float
        Largest stamp difference in s the difference is taken over.
    """
    velocity = np.asarray(current[0], dtype=float)
    if previous is None or not 0.0 < current[1] - previous[1] <= max_gap_s:
        return np.zeros_like(velocity)
    return reference_acceleration(previous[0], velocity, current[1] - previous[1])
