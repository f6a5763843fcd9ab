"""One simulated robot: plant, sensor, pose Kalman filter and eq. 17 controller in one step.

Pure core (numpy only). The ROS node, the offline simulator and the GA fitness
all advance a robot with :meth:`RobotCore.step`, so the order of operations is
defined once:

1. control ``u(k)`` from the pose estimate ``x_hat(k)`` (or the raw measurement);
2. the plant applies the wheel speeds for ``dt`` (limits, lag, process noise);
3. the sensor measures the new true pose, ``z(k+1)``;
4. the filter predicts with ``g_hat u(k)`` (the command times the identified plant gain,
   1 unless a tuner identified one) and corrects with ``z(k+1)``.

:class:`ExternalBaseCore` is the same robot without plant and sensor (a base behind
``cmd_vel``/``odom``): each measurement the base reports runs step 4 then step 1, so fed the
measurements a :class:`RobotCore` made it gives that core's commands (``test_robot_core``).
"""

from dataclasses import dataclass, field

import numpy as np

from omni_robot.controller import PidTrackingController
from omni_robot.kinematics import OmniGeometry
from omni_robot.plant import OmniPlant, PlantConfig
from omni_robot.pose_filter import PoseKalmanFilter
from omni_robot.sensor import PoseSensor

#: Default gains (x, y, theta) of eq. 17; see docs/ALGORITHMS.md for how they were chosen.
DEFAULT_KP = (4.0, 4.0, 4.0)
DEFAULT_KI = (0.5, 0.5, 0.5)
DEFAULT_KD = (0.05, 0.05, 0.05)


def matched_measurement_variance(sensor, floor_xy=1e-3, floor_theta=1e-3):
    """Diagonal of the pose filter's ``R`` matched to ``sensor``'s noise: ``sigma^2`` per axis,
    with sigma floored (m, rad) so that ``R > 0`` for an exact sensor."""
    xy, theta = max(sensor.sigma_xy, floor_xy) ** 2, max(sensor.sigma_theta, floor_theta) ** 2
    return (xy, xy, theta)


class RobotConfigError(ValueError):
    """Raised for an invalid robot configuration."""


@dataclass(frozen=True)
class RobotConfig:
    """Everything that defines one simulated robot.

    Parameters
    ----------
    nominal_geometry : OmniGeometry
        Geometry the controller assumes (the robot's datasheet).
    plant : PlantConfig
        The true plant (its geometry may differ from the nominal one).
    sensor : PoseSensor
        Measurement noise actually applied.
    kf_process_noise_density, kf_measurement_variance, kf_initial_variance : tuple
        Diagonals of the filter's Q, R and P0 (the filter's model, not the truth).
    kp, ki, kd : tuple
        Default gains of eq. 17.
    lead : tuple
        Default feedforward lead ``tau`` in s (0: eq. 17 as the paper writes it; the robot
        node starts at half its period, the zero-order hold's delay).
    control_on : str
        ``'estimate'`` (control on the Kalman estimate) or ``'measurement'``.
    """

    nominal_geometry: OmniGeometry = field(default_factory=OmniGeometry)
    plant: PlantConfig = field(default_factory=PlantConfig)
    sensor: PoseSensor = field(default_factory=PoseSensor)
    kf_process_noise_density: tuple = (1e-3, 1e-3, 1e-3)
    kf_measurement_variance: tuple = (1e-4, 1e-4, 1e-4)
    kf_initial_variance: tuple = (1e-2, 1e-2, 1e-2)
    kp: tuple = DEFAULT_KP
    ki: tuple = DEFAULT_KI
    kd: tuple = DEFAULT_KD
    lead: tuple = (0.0, 0.0, 0.0)
    control_on: str = 'estimate'

    def __post_init__(self):
        if self.control_on not in ('estimate', 'measurement'):
            raise RobotConfigError(
                f"control_on must be 'estimate' or 'measurement', got {self.control_on!r}")


@dataclass(frozen=True)
class StepResult:
    """What one robot step produced (everything a node publishes)."""

    velocity_command: np.ndarray
    expected_velocity: np.ndarray
    wheel_command: np.ndarray
    applied_wheel_speeds: np.ndarray
    true_pose: np.ndarray
    true_velocity: np.ndarray
    measurement: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    error: np.ndarray
    saturated: np.ndarray
    holding: bool


@dataclass(frozen=True)
class ControlResult:
    """Step 1's outputs: the commands and what the controller saw."""

    velocity: np.ndarray
    expected: np.ndarray
    wheels: np.ndarray
    error: np.ndarray
    saturated: np.ndarray
    holding: bool


def control(controller, feedback_pose, reference_pose, reference_velocity, dt,
            reference_acceleration=None):
    """Step 1 (eq. 17): the command from the feedback pose, or *hold* (zero wheel speeds and a
    reset controller) when ``reference_pose`` is None or the controller finds it invalid."""
    batch = np.shape(feedback_pose)[:-1]
    if reference_pose is None:
        controller.reset()
        zeros = np.zeros(batch + (3,))
        return ControlResult(zeros, zeros, np.zeros(batch + (4,)), zeros.copy(),
                             np.zeros(batch, dtype=bool), True)
    output = controller.step(feedback_pose, reference_pose, reference_velocity, dt,
                             reference_acceleration)
    return ControlResult(output.velocity, output.expected_velocity, output.wheel_speeds,
                         output.error, output.saturated, not output.valid)


def make_controller(config, batch_shape):
    """The eq. 17 controller of ``config`` for a batch."""
    controller = PidTrackingController(config.kp, config.ki, config.kd,
                                       config.nominal_geometry, config.plant.max_wheel_speed,
                                       batch_shape=batch_shape)
    controller.set_lead(config.lead)
    return controller


def make_filter(config, first_measurement):
    """The pose KF of ``config``, started at ``first_measurement``."""
    return PoseKalmanFilter(first_measurement, config.kf_process_noise_density,
                            config.kf_measurement_variance, config.kf_initial_variance)


class RobotCore:
    """Plant + sensor + pose KF + controller of one robot (or a batch).

    Parameters
    ----------
    config : RobotConfig
    initial_pose : array_like, shape (..., 3)
        True start pose; the filter starts from its first measurement.
    rng : numpy.random.Generator
        Source of process and measurement noise.
    """

    def __init__(self, config, initial_pose, rng):
        self.config = config
        self.rng = rng
        self.plant = OmniPlant(config.plant, initial_pose, rng)
        self.measurement = config.sensor.measure(self.plant.pose, rng)
        self.filter = make_filter(config, self.measurement)
        self.controller = make_controller(config, self.plant.pose.shape[:-1])

    def restart_noise(self, rng):
        """Draw the plant's and the sensor's noise from ``rng`` from now on
        (:class:`NoiseRestart`)."""
        self.rng = self.plant.rng = rng

    @property
    def feedback_pose(self):
        """Pose the controller acts on: the KF estimate or the raw measurement."""
        if self.config.control_on == 'measurement':
            return self.measurement
        return self.filter.state

    def step(self, reference_pose, reference_velocity, dt, reference_acceleration=None):
        """Advance the robot by ``dt``.

        Parameters
        ----------
        reference_pose, reference_velocity : array_like, shape (..., 3) or None
            Desired pose and feedforward velocity. ``None`` means *hold*: zero
            wheel speeds and a reset controller.
        dt : float
            Step in s.
        reference_acceleration : array_like, shape (..., 3), optional
            ``s_r_ddot`` for the controller's feedforward lead (default 0).

        Returns
        -------
        StepResult
        """
        command = control(self.controller, self.feedback_pose, reference_pose,
                          reference_velocity, dt, reference_acceleration)
        applied = self.plant.step(command.wheels, dt)
        self.measurement = self.config.sensor.measure(self.plant.pose, self.rng)
        self.filter.predict(command.expected, dt)
        self.filter.update(self.measurement)
        return StepResult(command.velocity, command.expected, command.wheels, applied,
                          self.plant.pose.copy(), self.plant.velocity.copy(),
                          self.measurement.copy(), self.filter.state.copy(),
                          self.filter.covariance, command.error, command.saturated,
                          command.holding)


class NoiseRestart:
    """A fresh noise generator of a simulated robot's seed at its trajectory's t = 0.

    A robot draws its plant and sensor noise every tick from its node's start, which falls at
    a different time before the trajectory's t = 0 in every run (DDS matching), so the same
    seed would not be the same noise along the trajectory, nor in a ``--base sim`` and a
    ``--base external`` run side by side. Both the robot node and ``base_sim`` draw the
    wheels' noise, then the sensor's, once a tick; restarting the generator at the first tick
    at or after t = 0 gives them the same sequence from there (up to the phase of their
    timers, under a tick).

    Parameters
    ----------
    seed : int
    """

    def __init__(self, seed):
        self.seed = seed
        self.origin_ns = None
        self.restarted = False

    def set_origin(self, origin_ns):
        """The trajectory's t = 0 (ns on the node's clock); the first one heard is kept."""
        if self.origin_ns is None:
            self.origin_ns = origin_ns

    def due(self, now_ns):
        """A new generator of the seed at the first call at or after t = 0, else None."""
        if self.restarted or self.origin_ns is None or now_ns < self.origin_ns:
            return None
        self.restarted = True
        return np.random.default_rng(self.seed)


class ExternalBaseCore:
    """Pose KF + controller of a robot whose plant and sensor are elsewhere.

    Parameters
    ----------
    config : RobotConfig
        Its nominal geometry, filter, gains and ``control_on`` are used (the plant's wheel
        limit too: the command is scaled to it as for a simulated robot); plant and sensor
        are not.
    first_measurement : array_like, shape (3,)
        The first pose the base reported (the filter starts there).
    """

    def __init__(self, config, first_measurement):
        self.config = config
        self.measurement = np.array(first_measurement, dtype=float)
        self.filter = make_filter(config, self.measurement)
        self.controller = make_controller(config, ())
        self.expected = np.zeros(3)

    def step(self, measurement, reference_pose, reference_velocity, dt, first=False,
             reference_acceleration=None):
        """Fuse ``measurement`` (step 4: predict over ``dt`` with the last expected velocity,
        correct; skipped for the ``first`` one, which started the filter), then the command
        (step 1, with ``reference_acceleration`` for the lead as in :meth:`RobotCore.step`).
        Returns a :class:`ControlResult`."""
        self.measurement = np.array(measurement, dtype=float)
        if not first:
            self.filter.predict(self.expected, dt)
            self.filter.update(self.measurement)
        feedback = self.measurement if self.config.control_on == 'measurement' \
            else self.filter.state
        command = control(self.controller, feedback, reference_pose, reference_velocity, dt,
                          reference_acceleration)
        self.expected = command.expected
        return command
