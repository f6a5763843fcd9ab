"""Pose Kalman filter for the omni robot (eq. 1-2).

Model: ``x(k) = A x(k-1) + B u(k-1) + w(k)`` with state ``x`` the pose
``(x, y, theta)``, ``A = I``, ``B = dt I`` and ``u`` the commanded world-frame
velocity; measurement ``z(k) = H x(k) + v(k)`` with ``H = I``.
The process noise covariance is ``Q dt`` (``Q`` a density per second, so the
filter behaves the same at any rate); ``R`` is the measurement covariance.
``Q``, ``R`` and ``P(0)`` are diagonal and ``A = H = I``, so ``P`` stays diagonal and
each axis is a scalar filter: the filter keeps the variances, ``P``'s diagonal
(:attr:`PoseKalmanFilter.variance`). The covariance update uses the Joseph form,
``P = (1 - K)^2 P- + K^2 R`` per axis, positive in floating point.

Pure core (numpy only); states broadcast over a leading batch shape.
"""

import numpy as np

from omni_robot.kinematics import wrap_angle
from omni_robot.plant import check_time_step


class FilterConfigError(ValueError):
    """Raised for a covariance that is not a valid diagonal (Q >= 0, R > 0, P0 > 0)."""


def _diagonal(values, name, strictly_positive):
    values = np.asarray(values, dtype=float)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise FilterConfigError(f'{name} must be 3 finite values, got {values.tolist()!r}')
    if strictly_positive and not np.all(values > 0.0):
        raise FilterConfigError(f'{name} must be > 0, got {values.tolist()!r}')
    if not np.all(values >= 0.0):
        raise FilterConfigError(f'{name} must be >= 0, got {values.tolist()!r}')
    return values


class PoseKalmanFilter:
    """Kalman estimate of a robot's pose from commanded velocity and pose measurements.

    Parameters
    ----------
    initial_pose : array_like, shape (..., 3)
        Initial estimate; its leading shape is the batch shape.
    process_noise_density : array_like, shape (3,)
        Diagonal of ``Q`` in m^2/s, m^2/s, rad^2/s.
    measurement_variance : array_like, shape (3,)
        Diagonal of ``R`` in m^2, m^2, rad^2 (must be > 0).
    initial_variance : array_like, shape (3,)
        Diagonal of the initial covariance ``P(0)``.
    """

    def __init__(self, initial_pose, process_noise_density=(1e-4, 1e-4, 1e-4),
                 measurement_variance=(1e-4, 1e-4, 1e-4), initial_variance=(1e-2, 1e-2, 1e-2)):
        self.process_noise_density = _diagonal(process_noise_density, 'Q', False)
        self.measurement_variance = _diagonal(measurement_variance, 'R', True)
        self.state = np.array(initial_pose, dtype=float)
        if self.state.shape[-1:] != (3,) or not np.all(np.isfinite(self.state)):
            raise FilterConfigError(f'initial_pose must be finite (..., 3), got {initial_pose!r}')
        initial = _diagonal(initial_variance, 'P0', True)
        #: ``P``'s diagonal, shape (..., 3) (the module docstring: ``P`` stays diagonal).
        self.variance = np.broadcast_to(initial, self.state.shape).copy()

    @property
    def covariance(self):
        """``P``, shape (..., 3, 3): the variances on its diagonal."""
        return self.variance[..., None] * np.eye(3)

    def predict(self, velocity, dt):
        """Time update: ``x- = x + dt u``, ``P- = P + Q dt``.

        Parameters
        ----------
        velocity : array_like, shape (..., 3)
            Commanded world-frame velocity ``u(k-1)``.
        dt : float
            Step in s.
        """
        check_time_step(dt)
        self.state = self.state + dt * np.asarray(velocity, dtype=float)
        self.state[..., 2] = wrap_angle(self.state[..., 2])
        self.variance = self.variance + dt * self.process_noise_density

    def update(self, measurement):
        """Measurement update with ``z(k)``: per axis ``K = P- / (P- + R)``,
        ``x = x- + K (z - x-)``, ``P = (1 - K)^2 P- + K^2 R`` (Joseph form).

        Parameters
        ----------
        measurement : array_like, shape (..., 3)
            Measured pose.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
            The innovation ``z - x-`` (heading wrapped).
        """
        innovation = np.asarray(measurement, dtype=float) - self.state
        innovation[..., 2] = wrap_angle(innovation[..., 2])
        prior = self.variance
        gain = prior / (prior + self.measurement_variance)
        self.state = self.state + gain * innovation
        self.state[..., 2] = wrap_angle(self.state[..., 2])
        residual = 1.0 - gain
        self.variance = residual * residual * prior + gain * gain * self.measurement_variance
        return innovation
