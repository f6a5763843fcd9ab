"""Leader reference trajectories with analytic velocities (paper §4 and more).

Pure core (numpy only). Every trajectory maps time ``t`` (s, scalar or array)
to a pose ``(x, y, theta)`` and its world-frame velocity ``(x_dot, y_dot,
theta_dot)``, the ``s_r`` and ``s_r_dot`` of eq. 17. Build one from a YAML
mapping with :func:`trajectory_from_config`.
"""

from dataclasses import dataclass
import math

import numpy as np


class TrajectoryConfigError(ValueError):
    """Raised for a trajectory description that is incomplete or not physical."""


def _stack(x, y, theta):
    x, y, theta = np.broadcast_arrays(x, y, theta)
    return np.stack([x, y, theta], axis=-1)


@dataclass(frozen=True)
class Circle:
    """``(cx + R cos wt, cy + R sin wt, heading)``; the paper's circle is R 1.75 m, w 0.35 rad/s."""

    radius: float = 1.75
    omega: float = 0.35
    heading: float = math.pi / 4
    center: tuple = (0.0, 0.0)

    def sample(self, t):
        """Pose and velocity at ``t``; arrays of shape ``t.shape + (3,)``."""
        wt = self.omega * np.asarray(t, dtype=float)
        pose = _stack(self.center[0] + self.radius * np.cos(wt),
                      self.center[1] + self.radius * np.sin(wt), self.heading)
        velocity = _stack(-self.radius * self.omega * np.sin(wt),
                          self.radius * self.omega * np.cos(wt), 0.0)
        return pose, velocity


@dataclass(frozen=True)
class Daisy:
    """Petal curve ``rho = b (a + r' cos(p w t))``, ``(cx + rho cos wt, cy + rho sin wt, heading)``.

    The paper's daisy has a = 0.6 m, r' = 0.42 m, p = 3, w = 0.35 rad/s; its
    text loses ``b`` and any centre offset (DESIGN.md): defaults b = 1, centre 0.
    """

    a: float = 0.6
    r_prime: float = 0.42
    petals: int = 3
    omega: float = 0.35
    b: float = 1.0
    heading: float = math.pi / 4
    center: tuple = (0.0, 0.0)

    def sample(self, t):
        """Pose and velocity at ``t``; arrays of shape ``t.shape + (3,)``."""
        wt = self.omega * np.asarray(t, dtype=float)
        rho = self.b * (self.a + self.r_prime * np.cos(self.petals * wt))
        rho_dot = -self.b * self.r_prime * self.petals * self.omega * np.sin(self.petals * wt)
        pose = _stack(self.center[0] + rho * np.cos(wt), self.center[1] + rho * np.sin(wt),
                      self.heading)
        velocity = _stack(rho_dot * np.cos(wt) - rho * self.omega * np.sin(wt),
                          rho_dot * np.sin(wt) + rho * self.omega * np.cos(wt), 0.0)
        return pose, velocity


@dataclass(frozen=True)
class Line:
    """Straight line from ``start`` at constant ``speed`` along ``direction`` (rad)."""

    start: tuple = (0.0, 0.0)
    direction: float = 0.0
    speed: float = 0.3
    heading: float = 0.0

    def sample(self, t):
        """Pose and velocity at ``t``; arrays of shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=float)
        vx, vy = self.speed * math.cos(self.direction), self.speed * math.sin(self.direction)
        pose = _stack(self.start[0] + vx * t, self.start[1] + vy * t, self.heading)
        return pose, _stack(np.full_like(t, vx), vy, 0.0)


@dataclass(frozen=True)
class FigureEight:
    """Lemniscate of Gerono ``(cx + A sin wt, cy + (B/2) sin 2wt, heading)``."""

    amplitude_x: float = 1.5
    amplitude_y: float = 1.5
    omega: float = 0.25
    heading: float = 0.0
    center: tuple = (0.0, 0.0)

    def sample(self, t):
        """Pose and velocity at ``t``; arrays of shape ``t.shape + (3,)``."""
        wt = self.omega * np.asarray(t, dtype=float)
        pose = _stack(self.center[0] + self.amplitude_x * np.sin(wt),
                      self.center[1] + 0.5 * self.amplitude_y * np.sin(2 * wt), self.heading)
        velocity = _stack(self.amplitude_x * self.omega * np.cos(wt),
                          self.amplitude_y * self.omega * np.cos(2 * wt), 0.0)
        return pose, velocity


class Waypoints:
    """Poses visited in order with minimum-jerk timing (zero velocity at every waypoint).

    Each segment ``i`` lasts ``T_i = max(|dp| / speed, |dtheta| / turn_rate) * 1.875``
    (1.875 is the peak/mean ratio of the minimum-jerk profile, so ``speed`` and
    ``turn_rate`` are the *peak* speeds); the blend is ``s(u) = 10u^3 - 15u^4 + 6u^5``.
    After the last waypoint the reference stays there.
    """

    def __init__(self, points, speed=0.3, turn_rate=0.5):
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
            raise TrajectoryConfigError('waypoints.points must be a list of at least 2 '
                                        '[x, y, theta] poses')
        if not np.all(np.isfinite(points)):
            raise TrajectoryConfigError('waypoints.points must be finite')
        for name, value in (('speed', speed), ('turn_rate', turn_rate)):
            if not (math.isfinite(value) and value > 0):
                raise TrajectoryConfigError(f'waypoints.{name} must be > 0, got {value!r}')
        steps = np.diff(points, axis=0)
        steps[:, 2] = np.pi - np.mod(np.pi - steps[:, 2], 2 * np.pi)
        durations = 1.875 * np.maximum(np.hypot(steps[:, 0], steps[:, 1]) / speed,
                                       np.abs(steps[:, 2]) / turn_rate)
        self.points = points
        self.steps = steps
        self.durations = np.maximum(durations, 1e-6)
        self.starts = np.concatenate([[0.0], np.cumsum(self.durations)])

    def sample(self, t):
        """Pose and velocity at ``t``; arrays of shape ``t.shape + (3,)``."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.starts[-1])
        index = np.clip(np.searchsorted(self.starts, t, side='right') - 1, 0,
                        len(self.durations) - 1)
        u = (t - self.starts[index]) / self.durations[index]
        blend = u ** 3 * (10 - 15 * u + 6 * u ** 2)
        blend_rate = 30 * u ** 2 * (1 - u) ** 2 / self.durations[index]
        pose = self.points[index] + blend[..., None] * self.steps[index]
        pose[..., 2] = np.pi - np.mod(np.pi - pose[..., 2], 2 * np.pi)
        return pose, blend_rate[..., None] * self.steps[index]


TRAJECTORY_TYPES = {'circle': Circle, 'daisy': Daisy, 'line': Line,
                    'figure_eight': FigureEight, 'waypoints': Waypoints}


def trajectory_from_config(config):
    """Build a trajectory from a mapping such as ``{"type": "circle", "radius": 1.75}``.

    Parameters
    ----------
    config : dict
        ``type`` is one of ``circle``, ``daisy``, ``line``, ``figure_eight``,
        ``waypoints``; the other keys are that class's fields.

    Returns
    -------
    object with a ``sample(t)`` method

    Raises
    ------
    TrajectoryConfigError
        Naming the unknown type or field, or the non-finite value.
    """
    if not isinstance(config, dict) or 'type' not in config:
        raise TrajectoryConfigError("trajectory must be a mapping with a 'type' field")
    kind = config['type']
    if kind not in TRAJECTORY_TYPES:
        raise TrajectoryConfigError(f'trajectory.type {kind!r} is not one of '
                                    f'{sorted(TRAJECTORY_TYPES)}')
    fields = {k: v for k, v in config.items() if k != 'type'}
    for key, value in fields.items():
        if key == 'points':
            continue
        values = value if isinstance(value, (list, tuple)) else [value]
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise TrajectoryConfigError(f'trajectory.{key} must be finite numbers, got {value!r}')
        if isinstance(value, list):
            fields[key] = tuple(value)
    try:
        trajectory = TRAJECTORY_TYPES[kind](**fields)
    except TypeError as error:
        raise TrajectoryConfigError(f'trajectory ({kind}): {error}') from None
    pose, velocity = trajectory.sample(0.0)
    if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(velocity))):
        raise TrajectoryConfigError(f'trajectory ({kind}) is not finite at t = 0')
    return trajectory
