"""Noisy pose sensor: the measurement side of eq. 1-2, ``z(k) = H y(k) + v(k)`` with ``H = I``.

Pure core (numpy only).
"""

from dataclasses import dataclass
import math

import numpy as np

from omni_robot.kinematics import wrap_angle


class SensorConfigError(ValueError):
    """Raised for a negative or non-finite sensor noise level."""


@dataclass(frozen=True)
class PoseSensor:
    """Pose measurement with additive Gaussian noise ``v(k) ~ N(0, R)``.

    Parameters
    ----------
    sigma_xy : float
        Position noise standard deviation in m (0 allowed: exact measurement).
    sigma_theta : float
        Heading noise standard deviation in rad (0 allowed).
    """

    sigma_xy: float = 0.0
    sigma_theta: float = 0.0

    def __post_init__(self):
        for name in ('sigma_xy', 'sigma_theta'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise SensorConfigError(f'{name} must be finite and >= 0, got {value!r}')

    def measure(self, pose, rng):
        """Return a noisy measurement of ``pose``.

        Parameters
        ----------
        pose : array_like, shape (..., 3)
            True pose ``(x, y, theta)``.
        rng : numpy.random.Generator
            Noise source.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
            Measured pose, heading wrapped to (-pi, pi].
        """
        pose = np.asarray(pose, dtype=float)
        if self.sigma_xy == 0.0 and self.sigma_theta == 0.0:
            return pose.copy()  # exact sensor: no draw, so the generator's stream is untouched
        sigma = np.array([self.sigma_xy, self.sigma_xy, self.sigma_theta])
        measured = pose + rng.standard_normal(pose.shape) * sigma
        measured[..., 2] = wrap_angle(measured[..., 2])
        return measured
