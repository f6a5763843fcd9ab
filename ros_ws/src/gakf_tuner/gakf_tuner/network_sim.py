"""Offline formation over a delayed, lossy network: broadcast leader-follower vs consensus.

Pure core (numpy only), on the nodes' cores (:class:`omni_robot.robot_core.RobotCore`, the
formation's :func:`follower_reference`, the :class:`GainAdapter`). A single file of ``N``
robots on the paper's circle; every robot broadcasts its estimate and expected velocity each
step; every link (sender, receiver) delivers a message ``delay_s`` late and loses it with
probability ``loss``, and the receiver keeps the last message that got through, moved forward
by its age along its velocity (what the follower node does with the stamp).

Controllers of a follower ``i`` (slot ``d_i`` in the leader's frame):

* ``broadcast`` (the paper's leader-follower): reference ``s_L (+) d_i`` from the leader's
  broadcast, the leader's velocity as feedforward.
* ``consensus`` (first-order consensus with a time-varying reference, Ren 2007, with the
  leader pinned): every neighbour ``j`` implies a virtual leader ``xi_j = s_j (-) d_j``
  (:func:`virtual_leader`); the reference is ``xi_bar (+) d_i`` with velocity ``xi_bar_dot``,
  ``xi_bar`` the neighbours' mean. With gains ``K_P = gamma, K_I = K_D = 0`` eq. 17 is then
  Ren's law ``xi_dot_i = xi_bar_dot - gamma (xi_i - xi_bar)``. Topologies
  (:func:`neighbours`): ``line`` (each follower hears the robots before and after it in the
  file) and ``ring`` (the followers in a ring), the leader pinned to the first follower or
  to all of them.
"""

from dataclasses import dataclass
import math

import numpy as np

from formation_broadcast.formation import follower_reference, virtual_leader
from formation_broadcast.scenario import DEFAULT_NOISE
from formation_broadcast.trajectories import trajectory_from_config
from gakf_tuner.adapter import GainAdapter
from gakf_tuner.formation_sim import FormationCase, broadcast_parameters, line_offsets
from omni_robot.robot_core import RobotCore

CONTROLLERS = ('broadcast', 'consensus')
TOPOLOGIES = ('line', 'ring')
PINNING = ('first', 'all')


def neighbours(topology, robots, pinned='first'):
    """For every follower ``1 .. robots - 1``, the robots it listens to (0 is the leader).

    ``line``: the predecessor and the successor in the file. ``ring``: the two followers
    beside it on a ring of the followers. ``pinned``: ``'first'`` (the leader is a neighbour
    of follower 1 only) or ``'all'`` (of every follower).
    """
    if pinned not in PINNING:
        raise ValueError(f"pinned must be one of {', '.join(PINNING)}, got {pinned!r}")
    if topology not in TOPOLOGIES:
        raise ValueError(f"topology must be one of {', '.join(TOPOLOGIES)}, got {topology!r}")
    if robots < 2:
        raise ValueError(f'a formation needs at least 2 robots, got {robots}')
    followers = list(range(1, robots))
    table = {}
    for i in followers:
        if topology == 'line':
            beside = {j for j in (i - 1, i + 1) if 1 <= j < robots}
        else:
            beside = {followers[(i - 1 + side) % len(followers)] for side in (-1, 1)} - {i}
        leader = {0} if pinned == 'all' or i == 1 else set()
        table[i] = tuple(sorted(beside | leader))
    return table


@dataclass(frozen=True)
class NetworkCase:
    """One condition: formation size, link delay and loss, noise.

    Parameters
    ----------
    robots : int
        Leader plus followers (a single file, ``spacing`` apart).
    delay_s : float
        Per-link delay, rounded to whole steps.
    loss : float
        Probability a message of one link is lost.
    noise : bool
        The paper's sensor and wheel noise (``DEFAULT_NOISE``) on every robot.
    """

    robots: int = 5
    delay_s: float = 0.0
    loss: float = 0.0
    noise: bool = False
    duration_s: float = 40.0
    dt: float = 0.02
    spacing: float = 1.0
    steady_from_s: float = 10.0

    def __post_init__(self):
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f'loss must be in [0, 1), got {self.loss}')
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0.0):
            raise ValueError(f'delay_s must be >= 0, got {self.delay_s}')

    def formation_case(self):
        """The FormationCase whose robots, trajectory and noise this case uses."""
        noise = DEFAULT_NOISE if self.noise else {}
        return FormationCase(offsets=line_offsets(self.robots - 1, self.spacing),
                             duration_s=self.duration_s, dt=self.dt, **noise)


class LossyLinks:
    """Every receiver's last message from every sender, delivered late and sometimes lost.

    Parameters
    ----------
    poses, velocities : numpy.ndarray, shape (R, N, 3)
        What every robot broadcasts at step 0 (also what everyone starts believing).
    lag : int
        Delay in steps.
    loss : float
        Probability a message of one link is lost.
    dt : float
        Step length (s), to move a held message forward by its age.
    rng : numpy.random.Generator
    """

    def __init__(self, poses, velocities, lag, loss, dt, rng):
        replications, robots = poses.shape[:2]
        self._lag, self._loss, self._dt, self._rng = lag, loss, dt, rng
        self._sent = [(poses.copy(), velocities.copy())]
        shape = (replications, robots, robots, 3)
        self._pose = np.broadcast_to(poses[:, None], shape).copy()
        self._velocity = np.broadcast_to(velocities[:, None], shape).copy()
        self._stamp = np.zeros(shape[:3], dtype=int)

    def send(self, poses, velocities):
        """Every robot broadcasts (one step later than the previous call)."""
        self._sent.append((poses.copy(), velocities.copy()))
        del self._sent[:-(self._lag + 1)]

    def heard(self, step):
        """``(pose, velocity)`` shape (R, receiver, sender, 3) at ``step``: the messages sent
        ``lag`` steps ago arrive unless lost, and every held one is moved forward by its age."""
        if step >= self._lag:
            poses, velocities = self._sent[0]
            arrived = self._rng.random(self._stamp.shape) >= self._loss
            self._pose = np.where(arrived[..., None], poses[:, None], self._pose)
            self._velocity = np.where(arrived[..., None], velocities[:, None], self._velocity)
            self._stamp = np.where(arrived, step - self._lag, self._stamp)
        age = (step - self._stamp)[..., None] * self._dt
        return self._pose + age * self._velocity, self._velocity


def consensus_reference(heard_pose, heard_velocity, receiver, listens_to, places):
    """Reference of follower ``receiver`` from the virtual leaders of the robots it hears.

    ``places[j]`` is robot j's Offset (``None`` for the leader). Returns ``(pose, velocity)``
    shape (R, 3); headings are averaged on the circle.
    """
    leaders = [virtual_leader(heard_pose[:, receiver, j], heard_velocity[:, receiver, j],
                              places[j]) if places[j] is not None
               else (heard_pose[:, receiver, j], heard_velocity[:, receiver, j])
               for j in listens_to]
    poses = np.stack([p for p, _ in leaders])
    mean_pose = poses.mean(axis=0)
    mean_pose[:, 2] = np.arctan2(np.sin(poses[..., 2]).sum(0), np.cos(poses[..., 2]).sum(0))
    mean_velocity = np.mean([v for _, v in leaders], axis=0)
    return follower_reference(mean_pose, mean_velocity, places[receiver])


def simulate_network(case, controller, replications, seed, gains=None, topology='line',
                     pinned='first', adapter_parameters=None):
    """Run ``replications`` independent copies of ``case`` with one controller.

    Parameters
    ----------
    case : NetworkCase
    controller : str
        ``'broadcast'`` or ``'consensus'``.
    replications : int
    seed : int
        Seeds the robots' noise and the links' losses.
    gains : tuple, optional
        Fixed ``(kp, ki, kd)``, each broadcastable to ``(replications, robots, 3)`` (a grid
        search passes one candidate per replication).
    topology, pinned : str
        The consensus's graph (:func:`neighbours`).
    adapter_parameters : AdapterParameters, optional
        Gains set every step by the GA-KF-RBFNN adapter instead (one per robot, co-located:
        its inputs do not cross the network).

    Returns
    -------
    dict
        ``max_rms_m`` and ``mean_rms_m`` over followers per replication (arrays): the
        ground-truth formation error (follower vs the leader's truth (+) its slot), RMS over
        ``t >= steady_from_s``.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                         f"{controller!r}")
    graph = neighbours(topology, case.robots, pinned) if controller == 'consensus' else None
    formation = case.formation_case()
    robots, dt = case.robots, case.dt
    batch = (replications, robots)
    steps = int(round(case.duration_s / dt))
    reference_pose, reference_velocity = trajectory_from_config(formation.trajectory).sample(
        np.arange(steps + 1) * dt)
    places = (None,) + formation.offsets
    start = np.array([reference_pose[0]] + [follower_reference(
        reference_pose[0], reference_velocity[0], o)[0] for o in formation.offsets])
    rng = np.random.default_rng(seed)
    core = RobotCore(formation.robot_config(), np.broadcast_to(start, batch + (3,)), rng)
    adapter = None
    if adapter_parameters is not None:
        adapter = GainAdapter(broadcast_parameters(adapter_parameters, batch))
        core.controller.set_gains(adapter.kp, adapter.ki, adapter.kd)
    elif gains is not None:
        core.controller.set_gains(*[np.broadcast_to(g, batch + (3,)) for g in gains])
    links = LossyLinks(core.filter.state.copy(), np.zeros(batch + (3,)),
                       int(round(case.delay_s / dt)), case.loss, dt, rng)
    references = np.empty(batch + (3,))
    velocities = np.empty(batch + (3,))
    errors = np.empty((steps, replications, robots - 1))
    for k in range(steps):
        heard_pose, heard_velocity = links.heard(k)
        references[:, 0], velocities[:, 0] = reference_pose[k], reference_velocity[k]
        for f in range(1, robots):
            if graph is None:
                references[:, f], velocities[:, f] = follower_reference(
                    heard_pose[:, f, 0], heard_velocity[:, f, 0], places[f])
            else:
                references[:, f], velocities[:, f] = consensus_reference(
                    heard_pose, heard_velocity, f, graph[f], places)
        result = core.step(references, velocities, dt)
        links.send(result.estimate, result.expected_velocity)
        if adapter is not None:
            target = references + dt * velocities
            target[:, 0] = reference_pose[k + 1]
            new = adapter.step(result.estimate, result.velocity_command, target, dt,
                               saturated=result.saturated, reference_velocity=velocities)
            core.controller.set_gains(new[..., 0, :], new[..., 1, :], new[..., 2, :])
            core.controller.set_plant_gain(adapter.plant_gain)
        truth = result.true_pose
        for f in range(1, robots):
            slot, _ = follower_reference(truth[:, 0], result.true_velocity[:, 0], places[f])
            errors[k, :, f - 1] = np.hypot(*(truth[:, f, :2] - slot[:, :2]).T)
    steady = errors[(np.arange(steps) + 1) * dt >= case.steady_from_s]
    rms = np.sqrt(np.mean(steady ** 2, axis=0))
    return {'max_rms_m': rms.max(axis=1), 'mean_rms_m': rms.mean(axis=1)}
