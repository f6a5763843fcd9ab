"""Metrics of a formation run from ground-truth samples (the ``metrics.json`` of a run).

Pure core (numpy only), fed either live by the monitor node or from a bag.
Times are relative to the leader's first reference (the trajectory's time origin).
"""

import numpy as np

from formation_broadcast.formation import follower_reference
from omni_robot.metrics import SETTLING_THRESHOLD_M, error_summary

#: Longest gap over which a reference is extrapolated with its velocity (s).
MAX_EXTRAPOLATION_S = 0.1


class _Series:
    def __init__(self):
        self.stamps, self.poses, self.velocities = [], [], []

    def add(self, stamp, pose, velocity):
        self.stamps.append(float(stamp))
        self.poses.append(np.asarray(pose, dtype=float))
        self.velocities.append(np.asarray(velocity, dtype=float))

    def arrays(self):
        order = np.argsort(self.stamps, kind='stable')
        stamps = np.asarray(self.stamps)[order]
        keep = np.concatenate([[True], np.diff(stamps) > 0]) if stamps.size else stamps.astype(bool)
        poses = np.reshape(self.poses, (-1, 3))[order][keep]
        velocities = np.reshape(self.velocities, (-1, 3))[order][keep]
        return stamps[keep], poses, velocities


def interpolate_pose(stamps, poses, times):
    """Linear interpolation of poses (heading unwrapped first) at ``times``."""
    heading = np.unwrap(poses[:, 2])
    return np.stack([np.interp(times, stamps, poses[:, 0]), np.interp(times, stamps, poses[:, 1]),
                     np.interp(times, stamps, heading)], axis=-1)


class RunMetrics:
    """Accumulates ground truth and leader references; computes the run's metrics.

    Parameters
    ----------
    leader : str
        Leader robot name.
    offsets : dict
        ``{follower_name: formation.Offset}``.
    rate_hz : float
        Nominal publish rate of every robot (for expected tick counts).
    steady_from_s : float
        Start of the window of RMS and max errors.
    """

    def __init__(self, leader, offsets, rate_hz, steady_from_s=10.0,
                 threshold=SETTLING_THRESHOLD_M):
        self.leader = leader
        self.offsets = dict(offsets)
        self.rate_hz = float(rate_hz)
        self.steady_from_s = float(steady_from_s)
        self.threshold = float(threshold)
        self.truth = {name: _Series() for name in [leader] + list(self.offsets)}
        self.reference = _Series()

    def add_ground_truth(self, robot, stamp, pose, velocity):
        """Record a ground-truth sample of ``robot`` (ignored for unknown robots)."""
        if robot in self.truth:
            self.truth[robot].add(stamp, pose, velocity)

    def add_reference(self, stamp, pose, velocity):
        """Record a leader reference sample."""
        self.reference.add(stamp, pose, velocity)

    def leader_error(self):
        """``(time, position error)`` of the leader against its reference."""
        ref_t, ref_pose, ref_vel = self.reference.arrays()
        t, pose, _ = self.truth[self.leader].arrays()
        if ref_t.size == 0 or t.size == 0:
            return np.empty(0), np.empty(0)
        t0 = ref_t[0]
        pose, t = pose[t >= t0], t[t >= t0]
        index = np.searchsorted(ref_t, t, side='right') - 1
        lag = np.clip(t - ref_t[index], 0.0, MAX_EXTRAPOLATION_S)
        reference = ref_pose[index, :2] + lag[:, None] * ref_vel[index, :2]
        return t - t0, np.hypot(*(pose[:, :2] - reference).T)

    def follower_error(self, name):
        """``(time, position error)`` of a follower against leader ground truth (+) offset."""
        ref_t = self.reference.arrays()[0]
        lead_t, lead_pose, lead_vel = self.truth[self.leader].arrays()
        t, pose, _ = self.truth[name].arrays()
        if ref_t.size == 0 or lead_t.size < 2 or t.size == 0:
            return np.empty(0), np.empty(0)
        t0 = ref_t[0]
        window = (t >= max(t0, lead_t[0])) & (t <= lead_t[-1])
        t, pose = t[window], pose[window]
        leader_pose = interpolate_pose(lead_t, lead_pose, t)
        leader_vel = np.stack([np.interp(t, lead_t, lead_vel[:, k]) for k in range(3)], axis=-1)
        slot, _ = follower_reference(leader_pose, leader_vel, self.offsets[name])
        return t - t0, np.hypot(*(pose[:, :2] - slot[:, :2]).T)

    def ticks(self, robot):
        """``{"expected", "missed"}`` from the ground-truth stamps of ``robot``."""
        t = self.truth[robot].arrays()[0]
        if t.size == 0:
            return {'expected': 0, 'missed': 0}
        expected = int(round((t[-1] - t[0]) * self.rate_hz)) + 1
        return {'expected': expected, 'missed': max(0, expected - int(t.size))}

    def load_timeseries(self, path):
        """Add every sample of a :meth:`save_timeseries` file (its robots that this run has)."""
        arrays = np.load(path)
        for name, series in list(self.truth.items()) + [('reference', self.reference)]:
            if f'{name}_t' in arrays:
                for sample in zip(arrays[f'{name}_t'], arrays[f'{name}_pose'],
                                  arrays[f'{name}_velocity']):
                    series.add(*sample)

    def save_timeseries(self, path):
        """Save every series to an ``.npz``: ``<robot>_t``, ``<robot>_pose``, ``<robot>_velocity``
        for each robot, and ``reference_*`` for the leader's reference."""
        arrays = {}
        for name, series in list(self.truth.items()) + [('reference', self.reference)]:
            t, pose, velocity = series.arrays()
            arrays.update({f'{name}_t': t, f'{name}_pose': pose, f'{name}_velocity': velocity})
        np.savez_compressed(path, **arrays)

    def compute(self, scenario, duration_s, noise):
        """The run's metrics dictionary (the ``metrics.json`` layout of the run script)."""
        time, error = self.leader_error()
        leader = error_summary(time, error, self.steady_from_s, self.threshold)
        followers = {}
        for name in self.offsets:
            time, error = self.follower_error(name)
            summary = error_summary(time, error, self.steady_from_s, self.threshold)
            followers[name] = {'settling_time_s': summary['settling_time_s'],
                               'rms_formation_error_m': summary['rms_m'],
                               'max_formation_error_m': summary['max_m']}
        return {
            'scenario': scenario, 'duration_s': float(duration_s), 'noise': bool(noise),
            'steady_from_s': self.steady_from_s,
            'leader': {'settling_time_s': leader['settling_time_s'],
                       'rms_error_m': leader['rms_m'], 'max_error_m': leader['max_m']},
            'followers': followers,
            'ticks': {name: self.ticks(name) for name in self.truth},
        }


def missed_ticks_by_window(stamps_by_robot, rate_hz, window_s):
    """Missed ticks of all robots pooled per ``window_s`` window, from their ground-truth
    stamps: a gap of ``g`` periods between two stamps is ``round(g) - 1`` missed ticks, counted
    in the window of the stamp that ends it (the first window starts at the earliest stamp).

    Parameters
    ----------
    stamps_by_robot : iterable of array_like
        Each robot's increasing stamps (s).
    rate_hz : float
    window_s : float

    Returns
    -------
    list of int
        One count per window up to the last stamp's.
    """
    stamps = [np.asarray(t, dtype=float) for t in stamps_by_robot]
    stamps = [t for t in stamps if t.size]
    if not stamps:
        return []
    start = min(t[0] for t in stamps)
    counts = np.zeros(int((max(t[-1] for t in stamps) - start) // window_s) + 1, dtype=int)
    for t in stamps:
        missed = np.maximum(np.round(np.diff(t) * rate_hz).astype(int) - 1, 0)
        np.add.at(counts, ((t[1:] - start) // window_s).astype(int), missed)
    return counts.tolist()
