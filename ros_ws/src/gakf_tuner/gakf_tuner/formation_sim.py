"""Offline leader-follower formation with a choice of controllers (for the controller study).

Pure core (numpy only), built from the same cores as the nodes: every robot is a
:class:`omni_robot.robot_core.RobotCore`, followers get ``leader estimate (+) offset``
with the leader's broadcast velocity as feedforward (:mod:`formation_broadcast.formation`),
and the gains come either from fixed values or from a :class:`GainAdapter`.
Runs are batched over seeds and robots: state shape ``(seeds, robots, ...)``.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from formation_broadcast.formation import Offset, follower_reference
from formation_broadcast.trajectories import trajectory_from_config
from gakf_tuner.adapter import GainAdapter
from omni_robot.controller import reference_acceleration
from omni_robot.kinematics import OmniGeometry
from omni_robot.metrics import error_summary
from omni_robot.plant import PlantConfig, changed_plant
from omni_robot.robot_core import RobotConfig, RobotCore, matched_measurement_variance
from omni_robot.sensor import PoseSensor

TRIANGLE = (Offset(-1.0, 0.6), Offset(-1.0, -0.6))


@dataclass(frozen=True)
class FormationCase:
    """One experimental condition.

    Parameters
    ----------
    trajectory : dict
        Leader trajectory config (``trajectory_from_config``).
    start_poses : tuple
        Start pose of the leader then each follower.
    offsets : tuple of Offset
        Follower offsets.
    duration_s, dt : float
    wheel_radius_scale, motor_time_constant, slip : float
        Plant mismatch (true / nominal).
    sensor_sigma_xy, sensor_sigma_theta, wheel_speed_noise_std : float
        Noise levels.
    control_on : str
        ``'estimate'`` or ``'measurement'``.
    plant_changes : tuple
        ``(time_s, field, value)`` changes of every robot's plant during the run
        (:func:`omni_robot.plant.changed_plant`).
    """

    trajectory: dict = field(default_factory=lambda: {
        'type': 'circle', 'radius': 1.75, 'omega': 0.35, 'heading': math.pi / 4})
    start_poses: tuple = ((1.25, -0.5, 0.0), (0.3, 0.2, 0.0), (1.0, -1.6, 0.0))
    offsets: tuple = TRIANGLE
    duration_s: float = 40.0
    dt: float = 0.02
    wheel_radius_scale: float = 1.0
    motor_time_constant: float = 0.0
    slip: float = 0.0
    sensor_sigma_xy: float = 0.0
    sensor_sigma_theta: float = 0.0
    wheel_speed_noise_std: float = 0.0
    control_on: str = 'estimate'
    plant_changes: tuple = ()

    def robot_config(self):
        """RobotConfig of every robot of this case."""
        nominal = OmniGeometry()
        plant = PlantConfig(
            geometry=OmniGeometry(wheel_radius=nominal.wheel_radius * self.wheel_radius_scale),
            motor_time_constant=self.motor_time_constant, slip=self.slip,
            wheel_speed_noise_std=self.wheel_speed_noise_std)
        sensor = PoseSensor(self.sensor_sigma_xy, self.sensor_sigma_theta)
        return RobotConfig(nominal_geometry=nominal, plant=plant, sensor=sensor,
                           kf_measurement_variance=matched_measurement_variance(sensor),
                           control_on=self.control_on)


def broadcast_parameters(parameters, batch_shape):
    """AdapterParameters of one individual repeated over ``batch_shape``."""
    arrays = {}
    for name in ('centres', 'widths', 'weights', 'kp', 'ki', 'kd', 'eta_gains'):
        value = np.asarray(getattr(parameters, name), dtype=float)
        arrays[name] = np.broadcast_to(value, tuple(batch_shape) + value.shape).copy()
    return replace(parameters, **arrays)


#: What the followers' lead is (the default first; the others for diagnostics): half a tick,
#: their own adapter's, or the leader's.
FOLLOWER_LEADS = ('half_tick', 'own', 'leader')


def formation_leads(adapter, dt, follower_lead='half_tick'):
    """Every robot's feedforward lead, shape ``(replications, robots, 3)``: the leader's
    (robot 0) from its adapter; the followers' ``dt / 2`` with a lead law, else 0.

    Only the leader's reference acceleration is a clean signal (the trajectory's); a
    follower's is a difference of the leader's noisy broadcast velocity, and its feedforward
    (the leader's command) already carries the leader's lead, so it keeps the zero-order
    hold's half step. ``follower_lead`` (one of :data:`FOLLOWER_LEADS`, or a number of
    seconds) replaces that for a diagnostic.
    """
    if follower_lead == 'own':
        return adapter.lead.copy()
    if follower_lead == 'leader':
        return np.repeat(adapter.lead[:, :1], adapter.lead.shape[1], axis=1)
    if follower_lead == 'half_tick':
        follower = dt / 2 if adapter.parameters.adaptation.uses_lead else 0.0
    else:
        follower = float(follower_lead)
    leads = np.full(adapter.lead.shape, follower)
    leads[:, 0] = adapter.lead[:, 0]
    return leads


def simulate_formation(case, replications, seed, gains=None, adapter_parameters=None,
                       steady_from_s=10.0, observe=None, follower_lead='half_tick'):
    """Run ``replications`` independent noisy copies of the formation at once.

    Parameters
    ----------
    case : FormationCase
    replications : int
        Independent runs, batched (their noise comes from one Generator seeded ``seed``).
    seed : int
    gains : tuple, optional
        Fixed ``(kp, ki, kd)`` (each 3 values) when no adapter is used.
    adapter_parameters : AdapterParameters, optional
        One individual (broadcast to every robot of every replication) or batched over
        ``(replications, robots)``.
    observe : callable, optional
        ``observe(time_s, adapter)`` after every adapter step (diagnostics read its state).
    follower_lead : str or float
        The followers' lead (:func:`formation_leads`; default half a tick).

    Returns
    -------
    dict
        Arrays over replications: ``leader_settling_s`` (nan = never), ``leader_rms_m``,
        ``follower_rms_m`` (mean over followers); and ``resets`` of the adapter.
    """
    robots = 1 + len(case.offsets)
    batch = (replications, robots)
    steps = int(round(case.duration_s / case.dt))
    reference_pose, reference_velocity = trajectory_from_config(case.trajectory).sample(
        np.arange(steps + 1) * case.dt)
    start = np.broadcast_to(np.asarray(case.start_poses, dtype=float), batch + (3,))
    core = RobotCore(case.robot_config(), start, np.random.default_rng(seed))
    adapter = None
    if adapter_parameters is not None:
        params = adapter_parameters
        if np.ndim(params.kp) == 1:
            params = broadcast_parameters(params, batch)
        adapter = GainAdapter(params)
        core.controller.set_gains(adapter.kp, adapter.ki, adapter.kd)
        core.controller.set_lead(formation_leads(adapter, case.dt, follower_lead))
    elif gains is not None:
        core.controller.set_gains(*[np.broadcast_to(g, batch + (3,)) for g in gains])
    errors_leader = np.empty((steps, replications))
    errors_follow = np.empty((steps, replications, robots - 1))
    references = np.empty(batch + (3,))
    velocities = np.empty(batch + (3,))
    broadcast_velocity = np.zeros(batch + (3,))
    previous_velocities = None
    pending = sorted(case.plant_changes)
    for k in range(steps):
        while pending and pending[0][0] <= k * case.dt:
            _, name, value = pending.pop(0)
            core.plant.config = changed_plant(core.plant.config, name, value,
                                              core.config.nominal_geometry.wheel_radius)
        # Followers: the leader's broadcast (estimate + its filter's velocity) (+) offset.
        leader_estimate = core.filter.state[:, 0]
        references[:, 0], velocities[:, 0] = reference_pose[k], reference_velocity[k]
        for f, offset in enumerate(case.offsets, start=1):
            references[:, f], velocities[:, f] = follower_reference(
                leader_estimate, broadcast_velocity[:, 0], offset)
        acceleration = reference_acceleration(previous_velocities, velocities, case.dt)
        previous_velocities = velocities.copy()
        result = core.step(references, velocities, case.dt, acceleration)
        broadcast_velocity = result.expected_velocity
        if adapter is not None:
            # s_r(k+1) of every robot, as the tuner node pairs an estimate with the reference
            # of its own stamp: the leader's trajectory, the followers' slot on the new broadcast.
            target = references.copy()
            target[:, 0] = reference_pose[k + 1]
            for f, offset in enumerate(case.offsets, start=1):
                target[:, f] = follower_reference(result.estimate[:, 0],
                                                  broadcast_velocity[:, 0], offset)[0]
            new = adapter.step(result.estimate, result.velocity_command, target, case.dt,
                               saturated=result.saturated, reference_acceleration=acceleration,
                               reference_velocity=velocities)
            core.controller.set_gains(new[..., 0, :], new[..., 1, :], new[..., 2, :])
            core.controller.set_plant_gain(adapter.plant_gain)
            if adapter.parameters.adaptation.adapts_lead:
                core.controller.set_lead(formation_leads(adapter, case.dt, follower_lead))
            if observe is not None:
                observe((k + 1) * case.dt, adapter)
        truth = result.true_pose
        errors_leader[k] = np.hypot(*(truth[:, 0, :2] - reference_pose[k + 1, :2]).T)
        for f, offset in enumerate(case.offsets, start=1):
            slot, _ = follower_reference(truth[:, 0], result.true_velocity[:, 0], offset)
            errors_follow[k, :, f - 1] = np.hypot(*(truth[:, f, :2] - slot[:, :2]).T)
    time = (np.arange(steps) + 1) * case.dt
    leader = [error_summary(time, errors_leader[:, r], steady_from_s) for r in range(replications)]
    follower = [np.mean([error_summary(time, errors_follow[:, r, f], steady_from_s)['rms_m']
                         for f in range(robots - 1)]) for r in range(replications)]
    return {
        'leader_settling_s': np.array([np.nan if m['settling_time_s'] is None
                                       else m['settling_time_s'] for m in leader]),
        'leader_rms_m': np.array([m['rms_m'] for m in leader]),
        'follower_rms_m': np.array(follower),
        'resets': 0 if adapter is None else adapter.resets,
    }


def line_offsets(count, spacing=1.0):
    """Leader-frame offsets of a single file: follower ``k`` is ``k * spacing`` behind."""
    return tuple(Offset(-spacing * k, 0.0) for k in range(1, count + 1))


def simulate_delayed_formation(topology, robots, delay_s, duration_s=40.0, dt=0.02,
                               predict=True, gains=((4.0,) * 3, (0.5,) * 3, (0.05,) * 3),
                               steady_from_s=10.0):
    """A single-file formation whose robots hear their target's broadcast ``delay_s`` late.

    Parameters
    ----------
    topology : str
        ``'broadcast'``: every follower follows the leader (one hop, offset ``k`` behind);
        ``'chain'``: follower ``k`` follows robot ``k - 1`` (one hop each, offset 1 behind),
        so the leader's motion reaches follower ``k`` after ``k`` hops.
    robots : int
        Leader plus followers.
    delay_s : float
        Per-hop communication delay, rounded to a whole number of steps ``dt``.
    predict : bool
        Move the delayed broadcast forward by its age along its velocity (what the follower
        node does with the stamp).

    Returns
    -------
    dict
        ``mean_rms_m`` and ``max_rms_m`` over followers of the ground-truth formation error
        (follower vs leader truth (+) its place in the file), over ``t >= steady_from_s``.
    """
    if topology not in ('broadcast', 'chain'):
        raise ValueError(f"topology must be 'broadcast' or 'chain', got {topology!r}")
    lag = int(round(delay_s / dt))
    steps = int(round(duration_s / dt))
    reference_pose, reference_velocity = trajectory_from_config(
        FormationCase().trajectory).sample(np.arange(steps + 1) * dt)
    places = line_offsets(robots - 1)
    start = np.array([reference_pose[0]] + [follower_reference(
        reference_pose[0], reference_velocity[0], o)[0] for o in places])
    core = RobotCore(FormationCase().robot_config(), start, np.random.default_rng(0))
    core.controller.set_gains(*[np.broadcast_to(g, (robots, 3)) for g in gains])
    history = [(core.filter.state.copy(), np.zeros((robots, 3)))] * (lag + 1)
    references = np.empty((robots, 3))
    velocities = np.empty((robots, 3))
    errors = np.empty((steps, robots - 1))
    hop = Offset(-1.0, 0.0)
    for k in range(steps):
        heard_pose, heard_velocity = history[-1 - lag]
        if predict and lag:
            heard_pose = heard_pose + lag * dt * heard_velocity
        references[0], velocities[0] = reference_pose[k], reference_velocity[k]
        for f in range(1, robots):
            target, offset = (0, places[f - 1]) if topology == 'broadcast' else (f - 1, hop)
            references[f], velocities[f] = follower_reference(
                heard_pose[target], heard_velocity[target], offset)
        result = core.step(references, velocities, dt)
        history.append((result.estimate.copy(), result.velocity_command.copy()))
        history = history[-(lag + 1):]
        truth = result.true_pose
        for f in range(1, robots):
            slot, _ = follower_reference(truth[0], result.true_velocity[0], places[f - 1])
            errors[k, f - 1] = np.hypot(*(truth[f, :2] - slot[:2]))
    steady = errors[(np.arange(steps) + 1) * dt >= steady_from_s]
    rms = np.sqrt(np.mean(steady ** 2, axis=0))
    return {'mean_rms_m': float(np.mean(rms)), 'max_rms_m': float(np.max(rms))}
