"""The GA's fitness: closed-loop tracking RMSE (eq. 11) of a robot tuned online by the adapter.

Pure core (numpy; numba for the compiled path). A chromosome (eq. §2.4:
``{C_j, B, W}``, plus the initial gains and the gain learning rates, see
docs/ALGORITHMS.md) decodes to :class:`gakf_tuner.adapter.AdapterParameters`.
Its fitness is the RMSE of the pose error (position, and heading times the lever
arm L) of a robot — the omni_robot :class:`RobotCore`, the same step the robot
node runs — tracking the training trajectory while a :class:`GainAdapter` sets
its gains every step.

:func:`simulate` runs the whole population through those cores at once (batch
shape ``(P,)``); :func:`evaluate_individually` runs them one individual at a
time, the reference the population paths are tested against;
:func:`evaluate_population`, the GA's fitness, runs the compiled transcription
of the same closed loop (:mod:`gakf_tuner.fused`) when it applies.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from formation_broadcast.trajectories import trajectory_from_config
from gakf_tuner import fused
from gakf_tuner.adapter import DEFAULT_BOUNDS, AdapterParameters, GainAdapter
from gakf_tuner.artifact import plain_dict
from gakf_tuner.rbf import TrainingSettings
from omni_robot.kinematics import OmniGeometry, wrap_angle
from omni_robot.plant import PlantConfig
from omni_robot.robot_core import RobotConfig, RobotCore
from omni_robot.sensor import PoseSensor

#: Gene ranges of the network parameters (scaled velocity units) and log10 learning rates.
CENTRE_RANGE = (-1.5, 1.5)
WIDTH_RANGE = (0.2, 3.0)
WEIGHT_RANGE = (-1.5, 1.5)
LOG_ETA_RANGE = (-2.0, 2.0)


@dataclass(frozen=True)
class TrainingScenario:
    """The closed-loop run that scores a chromosome.

    Defaults: the paper's circle for 60 s at 50 Hz from the documented start pose,
    on a *mismatched* plant (wheel radius 20 % smaller than the controller
    believes, 0.05 s motor lag) — on the nominal plant fixed gains already track
    to a millimetre and there is nothing for the adapter to learn. Noise off, so
    the fitness is deterministic.
    """

    trajectory: dict = field(default_factory=lambda: {
        'type': 'circle', 'radius': 1.75, 'omega': 0.35, 'heading': math.pi / 4})
    duration_s: float = 60.0
    dt: float = 0.02
    start_pose: tuple = (1.25, -0.5, 0.0)
    wheel_radius_scale: float = 0.8
    motor_time_constant: float = 0.05
    sensor_sigma_xy: float = 0.0
    sensor_sigma_theta: float = 0.0
    wheel_speed_noise_std: float = 0.0
    seed: int = 0

    def robot_config(self, kp, ki, kd):
        """The RobotConfig of the training plant with the given initial gains."""
        nominal = OmniGeometry()
        plant = PlantConfig(
            geometry=OmniGeometry(wheel_radius=nominal.wheel_radius * self.wheel_radius_scale),
            motor_time_constant=self.motor_time_constant,
            wheel_speed_noise_std=self.wheel_speed_noise_std)
        return RobotConfig(nominal_geometry=nominal, plant=plant,
                           sensor=PoseSensor(self.sensor_sigma_xy, self.sensor_sigma_theta),
                           kp=tuple(kp), ki=tuple(ki), kd=tuple(kd))

    def as_dict(self):
        """Plain-data form for the artifact's provenance."""
        return plain_dict(self)


@dataclass(frozen=True)
class Encoding:
    """Layout of a chromosome: genes of one individual as a flat vector.

    Parameters
    ----------
    hidden : int
        Hidden units ``m`` per axis network.
    bounds : dict
        Gain bounds (also the gene ranges of the initial gains).
    training : TrainingSettings
        Network learning settings shared by the population (not evolved).
    """

    hidden: int = 5
    bounds: dict = field(default_factory=lambda: dict(DEFAULT_BOUNDS))
    training: TrainingSettings = field(default_factory=TrainingSettings)

    def _blocks(self):
        m = self.hidden
        return [('centres', (3, m, 3), CENTRE_RANGE), ('widths', (3, m), WIDTH_RANGE),
                ('weights', (3, m), WEIGHT_RANGE), ('kp', (3,), self.bounds['kp']),
                ('ki', (3,), self.bounds['ki']), ('kd', (3,), self.bounds['kd']),
                ('log10_eta_gains', (3,), LOG_ETA_RANGE)]

    @property
    def size(self):
        """Number of genes."""
        return sum(int(np.prod(shape)) for _, shape, _ in self._blocks())

    def gene_bounds(self):
        """``(low, high)`` arrays of shape (size,)."""
        lows, highs = [], []
        for _, shape, (lo, hi) in self._blocks():
            count = int(np.prod(shape))
            lows.append(np.full(count, float(lo)))
            highs.append(np.full(count, float(hi)))
        return np.concatenate(lows), np.concatenate(highs)

    def decode(self, genes):
        """AdapterParameters (batch shape ``genes.shape[:-1]``) from genes (..., size)."""
        genes = np.asarray(genes, dtype=float)
        batch = genes.shape[:-1]
        values, start = {}, 0
        for name, shape, _ in self._blocks():
            count = int(np.prod(shape))
            values[name] = genes[..., start:start + count].reshape(batch + shape)
            start += count
        return AdapterParameters(
            centres=values['centres'], widths=values['widths'], weights=values['weights'],
            kp=values['kp'], ki=values['ki'], kd=values['kd'],
            eta_gains=10.0 ** values['log10_eta_gains'], training=self.training,
            bounds=dict(self.bounds))

    def random(self, rng, count):
        """``count`` chromosomes drawn uniformly within the gene bounds."""
        low, high = self.gene_bounds()
        return rng.uniform(low, high, (count, self.size))


def pose_error_squared(pose, reference_pose, heading_length):
    """``ex^2 + ey^2 + (L e_theta)^2``: the squared pose error of eq. 11's output ``y_p``.

    The heading error is weighted by the wheel lever arm ``L``, turning it into
    the arc length a wheel travels to correct it.
    """
    error = np.asarray(pose, dtype=float) - reference_pose
    error[..., 2] = wrap_angle(error[..., 2]) * heading_length
    return np.sum(error ** 2, axis=-1)


def simulate(parameters, scenario, adapt=True, record=False):
    """Closed-loop run of robots tuned by adapters; batch shape from ``parameters``.

    Parameters
    ----------
    parameters : AdapterParameters
        Batch shape ``()`` for one robot or ``(P,)`` for a population.
    scenario : TrainingScenario
    adapt : bool
        False: fixed initial gains (the network still identifies).
    record : bool
        Also return the error series and gains history.

    Returns
    -------
    numpy.ndarray or tuple
        RMSE of the pose error over the run (eq. 11, see :func:`pose_error_squared`),
        batch-shaped; with ``record``, ``(rmse, errors (N, ...), gains (N, ..., 3, 3),
        resets)`` where ``errors`` are the per-step pose errors.
    """
    batch = np.shape(parameters.kp)[:-1]
    heading_length = OmniGeometry().half_length
    reference_pose, reference_velocity = reference(scenario)
    steps = len(reference_pose) - 1
    adapter = GainAdapter(parameters, adapt=adapt)
    config = scenario.robot_config((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    start = np.broadcast_to(np.asarray(scenario.start_pose, dtype=float), batch + (3,))
    core = RobotCore(config, start, np.random.default_rng(scenario.seed))
    core.controller.set_gains(adapter.kp, adapter.ki, adapter.kd)
    squared = np.zeros(batch)
    errors, gains = [], []
    for k in range(steps):
        result = core.step(reference_pose[k], reference_velocity[k], scenario.dt)
        new_gains = adapter.step(result.estimate, result.velocity_command,
                                 reference_pose[k + 1], scenario.dt)
        core.controller.set_gains(new_gains[..., 0, :], new_gains[..., 1, :],
                                  new_gains[..., 2, :])
        error2 = pose_error_squared(result.true_pose, reference_pose[k + 1], heading_length)
        squared += error2
        if record:
            errors.append(np.sqrt(error2))
            gains.append(new_gains.copy())
    rmse = np.sqrt(squared / steps)
    if record:
        return rmse, np.array(errors), np.array(gains), adapter.resets
    return rmse


def take(parameters, index):
    """Individual ``index`` of a batched AdapterParameters."""
    arrays = {name: np.asarray(getattr(parameters, name))[index]
              for name in ('centres', 'widths', 'weights', 'kp', 'ki', 'kd', 'eta_gains')}
    return replace(parameters, **arrays)


def reference(scenario):
    """The training trajectory sampled at ``k dt``, ``k = 0 .. steps``: ``(pose, velocity)``."""
    steps = int(round(scenario.duration_s / scenario.dt))
    return trajectory_from_config(scenario.trajectory).sample(np.arange(steps + 1) * scenario.dt)


def evaluate_population(genes, encoding, scenario, compiled=True):
    """Fitness (eq. 11 RMSE) of every chromosome at once; shape (P,).

    With ``compiled`` and a scenario the compiled kernel reproduces
    (:func:`gakf_tuner.fused.supports`: noise off) the whole closed loop runs in
    :mod:`gakf_tuner.fused`; otherwise :func:`simulate` runs the node cores batched.
    """
    parameters = encoding.decode(genes)
    config = scenario.robot_config((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    if compiled and fused.supports(scenario, config):
        return fused.fitness(parameters.validate(), scenario, config, *reference(scenario))[0]
    return simulate(parameters, scenario)


def evaluate_individually(genes, encoding, scenario):
    """The same fitness, one chromosome at a time (the reference path)."""
    parameters = encoding.decode(genes)
    return np.array([simulate(take(parameters, i), scenario) for i in range(len(genes))])
