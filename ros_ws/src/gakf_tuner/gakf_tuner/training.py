"""The GA's fitness: closed-loop tracking RMSE (eq. 11) of a robot tuned online by the adapter.

The fitness of a chromosome is the mean, over the members of a :class:`ScenarioSet`
(plants and noise levels), of the weighted RMSE of the pose error: every step after
``steady_from_s`` (2 s) weighs 1, the transient before it ``transient_weight`` (0: eq. 11
over the whole run weighed the wheel-limited approach of the first second only, 96 % of its
squared error; a controller that has not settled by 2 s still pays for it). Noise comes from
:class:`NoiseTape` draws shared by every individual (common random numbers).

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

from formation_broadcast.scenario import DEFAULT_NOISE
from formation_broadcast.trajectories import trajectory_from_config
from gakf_tuner import fused
from gakf_tuner.adapter import (COEFFICIENTS, DEFAULT_BOUNDS, AdaptationSettings,
                                AdapterParameters, GainAdapter)
from gakf_tuner.artifact import plain_dict
from gakf_tuner.rbf import TrainingSettings
from omni_robot.controller import reference_acceleration
from omni_robot.kinematics import OmniGeometry, wrap_angle
from omni_robot.plant import PlantConfig
from omni_robot.robot_core import RobotConfig, RobotCore, matched_measurement_variance
from omni_robot.sensor import PoseSensor

#: Gene ranges of the network parameters (scaled velocity units) and log10 learning rates.
CENTRE_RANGE = (-1.5, 1.5)
WIDTH_RANGE = (0.2, 3.0)
WEIGHT_RANGE = (-1.5, 1.5)
LOG_ETA_RANGE = (-2.0, 2.0)
#: Gene ranges of the robustness coefficients (docs/ALGORITHMS.md, "Robust adaptation"):
#: dead zone in m, log10 of the leakage (1/s) and of the increment penalty (s).
DEAD_ZONE_RANGE = (0.0, 0.01)
LOG_LEAKAGE_RANGE = (-3.0, 0.0)
LOG_PENALTY_RANGE = (-4.0, 0.0)
#: log10 of the feedforward lead's rate (gradient step: 1/m^2; normalised step: 1/s) and the
#: initial lead (s).
LOG_LEAD_RATE_RANGE = (0.0, 3.0)
LOG_NORMALISED_LEAD_RATE_RANGE = (-1.0, 1.0)
INITIAL_LEAD_RANGE = (0.0, 0.1)
#: log10 of the noise schedule's scale sigma_n (m): 0.3 mm to 3 cm.
LOG_NOISE_SCALE_RANGE = (-3.5, -1.5)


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
    slip: float = 0.0
    sensor_sigma_xy: float = 0.0
    sensor_sigma_theta: float = 0.0
    wheel_speed_noise_std: float = 0.0
    seed: int = 0

    @property
    def noisy(self):
        """Whether any noise source is on."""
        return (self.sensor_sigma_xy > 0.0 or self.sensor_sigma_theta > 0.0
                or self.wheel_speed_noise_std > 0.0)

    def robot_config(self, kp=(1.0, 1.0, 1.0), ki=(0.0, 0.0, 0.0), kd=(0.0, 0.0, 0.0)):
        """The RobotConfig of the training plant with the given initial gains.

        The pose filter's measurement variance is matched to the sensor noise (floored at
        1 mm / 1 mrad), as in the controller study.
        """
        nominal = OmniGeometry()
        plant = PlantConfig(
            geometry=OmniGeometry(wheel_radius=nominal.wheel_radius * self.wheel_radius_scale),
            motor_time_constant=self.motor_time_constant, slip=self.slip,
            wheel_speed_noise_std=self.wheel_speed_noise_std)
        sensor = PoseSensor(self.sensor_sigma_xy, self.sensor_sigma_theta)
        extra = {'kf_measurement_variance': matched_measurement_variance(sensor)} \
            if self.noisy else {}
        return RobotConfig(nominal_geometry=nominal, plant=plant,
                           sensor=sensor, kp=tuple(kp), ki=tuple(ki), kd=tuple(kd), **extra)

    def steps(self):
        """Closed-loop steps of a run."""
        return int(round(self.duration_s / self.dt))

    def as_dict(self):
        """Plain-data form for the artifact's provenance."""
        return plain_dict(self)


class NoiseTape:
    """Pre-drawn standard normals for one run, served to the node cores as a Generator would.

    ``sensor`` (steps + 1, 3) feeds :meth:`PoseSensor.measure` (the first row the filter's
    start) and ``wheels`` (steps, 4) the plant's process noise; the compiled kernel reads the
    same arrays, so both paths see the same noise. Every element of a batch gets the same row
    (common random numbers: every individual of a generation meets the same draws).

    Parameters
    ----------
    steps : int
    rng : numpy.random.Generator
    """

    def __init__(self, steps, rng):
        self.sensor = rng.standard_normal((steps + 1, 3))
        self.wheels = rng.standard_normal((steps, 4))
        self._next = {3: 0, 4: 0}

    @classmethod
    def copy_of(cls, tape):
        """A tape with the same draws, served from the start."""
        copy = cls.__new__(cls)
        copy.sensor, copy.wheels, copy._next = tape.sensor, tape.wheels, {3: 0, 4: 0}
        return copy

    def _serve(self, size):
        rows = self.sensor if size[-1] == 3 else self.wheels
        index = self._next[size[-1]]
        self._next[size[-1]] = index + 1
        return np.broadcast_to(rows[index], size)

    def standard_normal(self, size):
        """The next sensor row (``size[-1] == 3``) broadcast to ``size``."""
        return self._serve(tuple(size))

    def normal(self, loc, scale, size):
        """``loc + scale *`` the next wheel row (``size[-1] == 4``) broadcast to ``size``."""
        return loc + scale * self._serve(tuple(size))


#: How a scenario set combines its members' RMSEs (:meth:`ScenarioSet.combine`).
AGGREGATES = ('mean', 'geometric')


@dataclass(frozen=True)
class ScenarioSet:
    """The runs a chromosome is scored on, and how a run's error becomes its fitness.

    Parameters
    ----------
    members : tuple of TrainingScenario
        Scored every generation on fresh noise draws; they share the trajectory, ``dt``,
        duration and start pose and differ in plant and noise.
    validation : tuple of TrainingScenario
        Held out: scored once on the final best, reported in the artifact's provenance.
    steady_from_s : float
        Start of the steady window; its steps weigh 1.
    transient_weight : float
        Weight of the steps before ``steady_from_s`` (settling still counts, but does not
        drown the steady tracking).
    aggregate : str
        How the members' RMSEs make one fitness: ``'mean'`` (arithmetic) or ``'geometric'``
        (the mean of their logarithms, exponentiated): a member scores by its ratio, so a
        noise-free run (errors of 0.1 mm) weighs as much as a noisy one (3 mm) instead of
        vanishing in the sum.
    """

    members: tuple
    validation: tuple = ()
    steady_from_s: float = 2.0
    transient_weight: float = 0.0
    aggregate: str = 'mean'

    def __post_init__(self):
        if not self.members:
            raise ValueError('a scenario set needs at least one member')
        first = self.members[0]
        for member in self.members + tuple(self.validation):
            for name in ('trajectory', 'duration_s', 'dt', 'start_pose'):
                if getattr(member, name) != getattr(first, name):
                    raise ValueError(f'scenario set members must share {name}')
        if not (0.0 <= self.steady_from_s < first.duration_s):
            raise ValueError(f'steady_from_s must be in [0, duration), got {self.steady_from_s}')
        if not (math.isfinite(self.transient_weight) and self.transient_weight >= 0.0):
            raise ValueError(f'transient_weight must be >= 0, got {self.transient_weight}')
        if self.aggregate not in AGGREGATES:
            raise ValueError(f'aggregate must be one of {AGGREGATES}, got {self.aggregate!r}')

    def combine(self, member_rmse):
        """One fitness per chromosome from the RMSE of each member (last axis)."""
        member_rmse = np.asarray(member_rmse, dtype=float)
        if self.aggregate == 'geometric':
            return np.exp(np.mean(np.log(member_rmse), axis=-1))
        return np.mean(member_rmse, axis=-1)

    def error_weights(self):
        """Weight of each step's squared error, shape (steps,) (step k scores time (k+1) dt)."""
        first = self.members[0]
        time = (np.arange(first.steps()) + 1) * first.dt
        return np.where(time >= self.steady_from_s, 1.0, self.transient_weight)

    def draw(self, generation):
        """One NoiseTape per member for ``generation`` (fresh each generation, seeded by the
        member's seed and the generation, so a run is reproducible)."""
        return [NoiseTape(m.steps(), np.random.default_rng([m.seed, generation]))
                for m in self.members]

    def as_dict(self):
        """Plain-data form for the artifact's provenance."""
        return {'members': [m.as_dict() for m in self.members],
                'validation': [m.as_dict() for m in self.validation],
                'steady_from_s': self.steady_from_s, 'transient_weight': self.transient_weight,
                'aggregate': self.aggregate}


def noisy_set(duration_s=30.0, seed=0, steady_from_s=2.0, aggregate='geometric'):
    """The default training set: the paper's noise (sensor 1 cm / 0.01 rad, wheels 0.2 rad/s)
    on the nominal robot and three mismatched ones (radius -15 %, lag 0.05 s, slip 10 %),
    one noise-free run (radius -10 % with lag 0.05 s: without noise the best gains are
    higher, and one law has to serve both), and a held-out validation set of other
    mismatches (radius -25 %, lag 0.08 s + radius -10 %, noise off on radius -20 %). The
    controller study's plants (radius -20 %, lag 0.1 s, slip 15 %) are in neither. The
    members combine by their geometric mean (since 2026-12-16; ``aggregate='mean'`` is the
    arithmetic mean the optimiser study was run with)."""
    noise = dict(DEFAULT_NOISE)
    base = replace(TrainingScenario(), duration_s=duration_s, wheel_radius_scale=1.0,
                   motor_time_constant=0.0)
    members = (replace(base, **noise, seed=seed),
               replace(base, **noise, wheel_radius_scale=0.85, seed=seed + 1),
               replace(base, **noise, motor_time_constant=0.05, seed=seed + 2),
               replace(base, **noise, slip=0.1, seed=seed + 3),
               replace(base, wheel_radius_scale=0.9, motor_time_constant=0.05, seed=seed + 4))
    validation = (replace(base, **noise, wheel_radius_scale=0.75, seed=seed + 100),
                  replace(base, **noise, wheel_radius_scale=0.9, motor_time_constant=0.08,
                          seed=seed + 101),
                  replace(base, wheel_radius_scale=0.8, seed=seed + 102))
    return ScenarioSet(members, validation, steady_from_s=steady_from_s, aggregate=aggregate)


def as_set(scenario):
    """A ScenarioSet as is; a single TrainingScenario as a one-member set weighing every step
    alike (eq. 11 over the whole run)."""
    if isinstance(scenario, ScenarioSet):
        return scenario
    return ScenarioSet((scenario,), steady_from_s=0.0, transient_weight=1.0)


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
    adaptation : AdaptationSettings
        The gain law (shared; the paper's by default).
    robust_genes : bool
        Also evolve the dead zone and the log10 leakage and increment penalty (3 genes; the
        values in ``adaptation`` are then replaced by the genes'), and give the x and y axes
        one initial gain gene each for K_P, K_I, K_D.
    lead_genes : bool
        Also evolve the log10 lead rate and the initial feedforward lead (2 genes; needs
        ``robust_genes``; the rate's range follows ``adaptation.lead_step``;
        docs/ALGORITHMS.md "Feedforward lead").
    noise_genes : bool
        Also evolve log10 of the noise schedule's ``sigma_n`` (1 gene; needs ``robust_genes``;
        docs/ALGORITHMS.md "Noise schedule").
    """

    hidden: int = 5
    bounds: dict = field(default_factory=lambda: dict(DEFAULT_BOUNDS))
    training: TrainingSettings = field(default_factory=TrainingSettings)
    adaptation: AdaptationSettings = field(default_factory=AdaptationSettings)
    robust_genes: bool = False
    lead_genes: bool = False
    noise_genes: bool = False

    def __post_init__(self):
        for name in ('lead_genes', 'noise_genes'):
            if getattr(self, name) and not self.robust_genes:
                raise ValueError(f'{name} needs robust_genes')

    def _blocks(self):
        m = self.hidden
        blocks = [('centres', (3, m, 3), CENTRE_RANGE), ('widths', (3, m), WIDTH_RANGE),
                  ('weights', (3, m), WEIGHT_RANGE)]
        # With robust genes the world x and y axes share their initial gains (the robot is
        # symmetric; separate genes let the GA fit a twofold x/y difference to one run).
        gain_shape = (2,) if self.robust_genes else (3,)
        blocks += [(gain, gain_shape, self.bounds[gain]) for gain in ('kp', 'ki', 'kd')]
        blocks += [('log10_eta_gains', (3,), LOG_ETA_RANGE)]
        if self.robust_genes:
            blocks += [('dead_zone', (), DEAD_ZONE_RANGE), ('log10_leakage', (), LOG_LEAKAGE_RANGE),
                       ('log10_increment_penalty', (), LOG_PENALTY_RANGE)]
        if self.lead_genes:
            rates = LOG_NORMALISED_LEAD_RATE_RANGE if self.adaptation.lead_step == 'normalised' \
                else LOG_LEAD_RATE_RANGE
            blocks += [('log10_lead_rate', (), rates),
                       ('initial_lead', (), INITIAL_LEAD_RANGE)]
        if self.noise_genes:
            blocks += [('log10_noise_scale', (), LOG_NOISE_SCALE_RANGE)]
        return blocks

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
        if self.robust_genes:
            for gain in ('kp', 'ki', 'kd'):
                xy, theta = values[gain][..., :1], values[gain][..., 1:]
                values[gain] = np.concatenate([xy, xy, theta], axis=-1)
        adaptation = self.adaptation
        if self.robust_genes:
            adaptation = replace(adaptation, dead_zone=values['dead_zone'],
                                 leakage=10.0 ** values['log10_leakage'],
                                 increment_penalty=10.0 ** values['log10_increment_penalty'])
        if self.lead_genes:
            adaptation = replace(adaptation, lead_rate=10.0 ** values['log10_lead_rate'],
                                 initial_lead=values['initial_lead'])
        if self.noise_genes:
            adaptation = replace(adaptation, noise_scale=10.0 ** values['log10_noise_scale'])
        return AdapterParameters(
            centres=values['centres'], widths=values['widths'], weights=values['weights'],
            kp=values['kp'], ki=values['ki'], kd=values['kd'],
            eta_gains=10.0 ** values['log10_eta_gains'], training=self.training,
            bounds=dict(self.bounds), adaptation=adaptation)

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


def simulate(parameters, scenario, adapt=True, record=False, noise=None, error_weights=None):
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
    noise : NoiseTape, optional
        The run's noise (default: drawn from ``scenario.seed``); unused without noise.
    error_weights : numpy.ndarray, shape (steps,), optional
        Weight of each step's squared error (default: all 1, eq. 11 over the whole run).

    Returns
    -------
    numpy.ndarray or tuple
        Weighted RMSE of the pose error over the run (eq. 11, see
        :func:`pose_error_squared`), batch-shaped; with ``record``, ``(rmse, errors (N, ...),
        gains (N, ..., 3, 3), resets)`` where ``errors`` are the per-step pose errors.
    """
    batch = np.shape(parameters.kp)[:-1]
    heading_length = OmniGeometry().half_length
    reference_pose, reference_velocity = reference(scenario)
    steps = len(reference_pose) - 1
    weights = np.ones(steps) if error_weights is None else np.asarray(error_weights, dtype=float)
    noise = (NoiseTape(steps, np.random.default_rng(scenario.seed)) if noise is None
             else NoiseTape.copy_of(noise))
    adapter = GainAdapter(parameters, adapt=adapt)
    config = scenario.robot_config()
    start = np.broadcast_to(np.asarray(scenario.start_pose, dtype=float), batch + (3,))
    core = RobotCore(config, start, noise)
    core.controller.set_gains(adapter.kp, adapter.ki, adapter.kd)
    core.controller.set_lead(adapter.lead)
    squared = np.zeros(batch)
    errors, gains = [], []
    for k in range(steps):
        acceleration = reference_acceleration(reference_velocity[k - 1] if k else None,
                                              reference_velocity[k], scenario.dt)
        result = core.step(reference_pose[k], reference_velocity[k], scenario.dt, acceleration)
        new_gains = adapter.step(result.estimate, result.velocity_command,
                                 reference_pose[k + 1], scenario.dt, saturated=result.saturated,
                                 reference_acceleration=acceleration,
                                 reference_velocity=reference_velocity[k])
        core.controller.set_gains(new_gains[..., 0, :], new_gains[..., 1, :],
                                  new_gains[..., 2, :])
        core.controller.set_plant_gain(adapter.plant_gain)
        if parameters.adaptation.adapts_lead:
            core.controller.set_lead(adapter.lead)
        error2 = pose_error_squared(result.true_pose, reference_pose[k + 1], heading_length)
        squared += weights[k] * error2
        if record:
            errors.append(np.sqrt(error2))
            gains.append(new_gains.copy())
    rmse = np.sqrt(squared / np.sum(weights))
    if record:
        return rmse, np.array(errors), np.array(gains), adapter.resets
    return rmse


def take(parameters, index):
    """Individual ``index`` of a batched AdapterParameters."""
    arrays = {name: np.asarray(getattr(parameters, name))[index]
              for name in ('centres', 'widths', 'weights', 'kp', 'ki', 'kd', 'eta_gains')}
    adaptation = parameters.adaptation
    coefficients = {name: float(np.broadcast_to(getattr(adaptation, name),
                                                np.shape(parameters.kp)[:-1])[index])
                    for name in COEFFICIENTS}
    return replace(parameters, **arrays, adaptation=replace(adaptation, **coefficients))


def reference(scenario):
    """The training trajectory sampled at ``k dt``, ``k = 0 .. steps``: ``(pose, velocity)``."""
    steps = int(round(scenario.duration_s / scenario.dt))
    return trajectory_from_config(scenario.trajectory).sample(np.arange(steps + 1) * scenario.dt)


def evaluate_population(genes, encoding, scenarios, noise=None, compiled=True, adapt=True):
    """Fitness of every chromosome at once: the weighted RMSE (eq. 11) of each of the set's
    members, combined by :meth:`ScenarioSet.combine`; shape (P,).

    Parameters
    ----------
    genes : numpy.ndarray, shape (P, size)
    encoding : Encoding
    scenarios : ScenarioSet or TrainingScenario
        A single scenario counts as a one-member set weighing every step alike.
    noise : list of NoiseTape, optional
        One per member (default: :meth:`ScenarioSet.draw` of generation 0).
    compiled : bool
        Run the compiled kernel (:mod:`gakf_tuner.fused`) where it applies; otherwise
        :func:`simulate` runs the node cores batched.
    adapt : bool
        False keeps the initial gains (the fixed-gain baseline's fitness).
    """
    return as_set(scenarios).combine(member_fitness(genes, encoding, scenarios, noise,
                                                    compiled, adapt))


def member_fitness(genes, encoding, scenarios, noise=None, compiled=True, adapt=True):
    """Weighted RMSE of every chromosome on every member; shape (P, members)."""
    return parameters_fitness(encoding.decode(genes), scenarios, noise, compiled, adapt)


def parameters_fitness(parameters, scenarios, noise=None, compiled=True, adapt=True):
    """:func:`member_fitness` of decoded AdapterParameters (batch shape ``(P,)``)."""
    scenarios = as_set(scenarios)
    noise = scenarios.draw(0) if noise is None else noise
    configs = [m.robot_config() for m in scenarios.members]
    weights = scenarios.error_weights()
    if compiled and all(fused.supports(m, c) for m, c in zip(scenarios.members, configs)):
        return fused.fitness(parameters.validate(), scenarios.members, configs,
                             *reference(scenarios.members[0]), noise, weights, adapt=adapt)[0]
    return np.stack([simulate(parameters, member, adapt=adapt, noise=tape, error_weights=weights)
                     for member, tape in zip(scenarios.members, noise)], axis=-1)


def evaluate_individually(genes, encoding, scenarios, noise=None, adapt=True):
    """The same fitness, one chromosome and one member at a time (the reference path)."""
    scenarios = as_set(scenarios)
    noise = scenarios.draw(0) if noise is None else noise
    parameters = encoding.decode(genes)
    weights = scenarios.error_weights()
    return np.array([scenarios.combine([simulate(take(parameters, i), member, adapt=adapt,
                                                 noise=tape, error_weights=weights)
                                        for member, tape in zip(scenarios.members, noise)])
                     for i in range(len(genes))])
