"""Simulated omni robot plant: wheel limits, motor lag, process noise, pose integration.

Pure core (numpy only). Implements the process side of eq. 1-2: the true pose
evolves with the *applied* wheel speeds, which are the commanded speeds after
the physical speed limit, an optional first-order motor lag and additive
Gaussian process noise ``w(k)``; the pose follows eq. 14 integrated with an
explicit ``dt`` (forward Euler, heading of the start of the step).

State arrays broadcast over a leading batch shape so a whole population can be
simulated at once (``batch_shape=(n,)``); ``batch_shape=()`` is one robot.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from omni_robot.kinematics import OmniGeometry, velocity_from_wheel_speeds, wrap_angle


class PlantConfigError(ValueError):
    """Raised for a non-physical plant configuration."""


class TimeStepError(ValueError):
    """Raised when a step is asked for with ``dt <= 0`` or a non-finite ``dt``."""


def check_time_step(dt):
    """Validate a time step.

    Parameters
    ----------
    dt : float
        Step length in s.

    Raises
    ------
    TimeStepError
        If ``dt`` is not finite or not positive.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise TimeStepError(f'dt must be finite and > 0, got {dt!r}')


@dataclass(frozen=True)
class PlantConfig:
    """Physical parameters of the simulated robot.

    Parameters
    ----------
    geometry : OmniGeometry
        The robot's *true* geometry (may differ from the controller's nominal one
        to model a mismatched plant, e.g. a worn wheel radius).
    max_wheel_speed : float
        Physical wheel angular speed limit in rad/s; applied speeds never exceed it.
    motor_time_constant : float
        First-order motor lag ``tau`` in s; 0 means the wheels follow at once.
    wheel_speed_noise_std : float
        Standard deviation of the additive process noise on each applied wheel
        speed in rad/s (eq. 1-2, ``w(k)``); 0 disables it.
    slip : float
        Fraction of wheel rim speed lost to slip, in [0, 1).
    """

    geometry: OmniGeometry = field(default_factory=OmniGeometry)
    max_wheel_speed: float = 30.0
    motor_time_constant: float = 0.0
    wheel_speed_noise_std: float = 0.0
    slip: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.max_wheel_speed) and self.max_wheel_speed > 0.0):
            raise PlantConfigError(
                f'max_wheel_speed must be finite and > 0, got {self.max_wheel_speed!r}')
        for name in ('motor_time_constant', 'wheel_speed_noise_std'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise PlantConfigError(f'{name} must be finite and >= 0, got {value!r}')
        if not (math.isfinite(self.slip) and 0.0 <= self.slip < 1.0):
            raise PlantConfigError(f'slip must be in [0, 1), got {self.slip!r}')


#: Plant fields a scenario may change mid-run (robot parameter names; see :func:`changed_plant`).
PLANT_CHANGE_FIELDS = ('plant_wheel_radius_scale', 'motor_time_constant', 'slip')


def changed_plant(config, field, value, nominal_radius):
    """``config`` with one physical field changed (a worn wheel, a slower motor, more slip).

    Parameters
    ----------
    config : PlantConfig
    field : str
        One of :data:`PLANT_CHANGE_FIELDS`; ``plant_wheel_radius_scale`` sets the true wheel
        radius to ``value * nominal_radius``.
    value : float
    nominal_radius : float
        The controller's (nominal) wheel radius in m.

    Raises
    ------
    PlantConfigError
        For an unknown field or a value the plant refuses.
    """
    if field == 'plant_wheel_radius_scale':
        if not (math.isfinite(value) and value > 0.0):
            raise PlantConfigError(f'plant_wheel_radius_scale must be > 0, got {value!r}')
        geometry = replace(config.geometry, wheel_radius=nominal_radius * value)
        return replace(config, geometry=geometry)
    if field in ('motor_time_constant', 'slip'):
        return replace(config, **{field: value})
    raise PlantConfigError(f'plant change field must be one of {PLANT_CHANGE_FIELDS}, '
                           f'got {field!r}')


class OmniPlant:
    """True state of one robot (or a batch of robots) integrated from wheel speeds.

    Parameters
    ----------
    config : PlantConfig
        Physical parameters.
    initial_pose : array_like, shape (..., 3)
        Start pose ``(x, y, theta)``; its leading shape is the batch shape.
    rng : numpy.random.Generator
        Source of the process noise.
    """

    def __init__(self, config, initial_pose, rng):
        self.config = config
        self.rng = rng
        self.pose = np.array(initial_pose, dtype=float)
        if self.pose.shape[-1:] != (3,) or not np.all(np.isfinite(self.pose)):
            raise PlantConfigError(f'initial_pose must be finite (..., 3), got {initial_pose!r}')
        self.pose[..., 2] = wrap_angle(self.pose[..., 2])
        self.wheel_state = np.zeros(self.pose.shape[:-1] + (4,))
        self.applied_wheel_speeds = np.zeros_like(self.wheel_state)
        self.velocity = np.zeros_like(self.pose)

    def step(self, commanded_wheel_speeds, dt):
        """Advance the plant by ``dt``.

        Parameters
        ----------
        commanded_wheel_speeds : array_like, shape (..., 4)
            Wheel angular speed commands in rad/s. Non-finite commands are
            treated as zero (the robot stops rather than runs away).
        dt : float
            Step in s.

        Returns
        -------
        numpy.ndarray, shape (..., 4)
            The wheel speeds actually applied during the step (after limit, lag
            and noise), in rad/s.
        """
        check_time_step(dt)
        cfg = self.config
        command = np.asarray(commanded_wheel_speeds, dtype=float)
        command = np.where(np.isfinite(command), command, 0.0)
        command = np.clip(command, -cfg.max_wheel_speed, cfg.max_wheel_speed)
        if cfg.motor_time_constant > 0.0:
            blend = 1.0 - math.exp(-dt / cfg.motor_time_constant)
            self.wheel_state = self.wheel_state + blend * (command - self.wheel_state)
        else:
            self.wheel_state = command
        applied = self.wheel_state
        if cfg.wheel_speed_noise_std > 0.0:
            applied = applied + self.rng.normal(0.0, cfg.wheel_speed_noise_std, applied.shape)
        applied = np.clip(applied, -cfg.max_wheel_speed, cfg.max_wheel_speed)
        self.velocity = velocity_from_wheel_speeds(
            self.pose[..., 2], (1.0 - cfg.slip) * applied, cfg.geometry)
        self.pose = self.pose + dt * self.velocity
        self.pose[..., 2] = wrap_angle(self.pose[..., 2])
        self.applied_wheel_speeds = applied
        return applied
