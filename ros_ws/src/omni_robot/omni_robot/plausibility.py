"""Plausibility gate: refuse robot states that the sender could not physically have.

Pure core (numpy). Message validation (:mod:`omni_robot.messages`) refuses what is
malformed: NaN, a bad quaternion, a wrong frame. This gate refuses what is well formed but
impossible, as a localisation filter gates an outlier by its innovation. One
:class:`PlausibilityGate` per subscriber keeps a *track* per sender, its last accepted
``(stamp, pose, velocity)`` and the receive time. A message is accepted when

* its stamp is positive and at most ``future_tolerance_s`` ahead of the receiver's clock;
* its speed and turn rate are within the sender's limits;
* its pose lies within ``speed_limit * dt + margin`` (heading: ``rate_limit * dt +
  heading_margin``) of the track moved forward by its velocity over ``dt``, the stamp
  difference, with ``margin = position_margin + min(covariance_sigmas * sigma,
  max_covariance_margin)`` (``sigma`` the message's own position standard deviation; capped,
  so that a forged covariance cannot open the gate);
* its stamp is newer than the track's (an older one is ``out_of_order``).

A sender without a live track (never heard, or its track older than ``track_timeout_s``) is
*acquired* only after ``reacquire_count`` consecutive mutually consistent messages (each
within the gate of the one before). A sender whose messages stopped fitting its track (a
relocalisation, a restarted robot, a clock jumped back) is re-acquired the same way, but only
if the old track received nothing since the new one began: a forged stream, however
consistent, cannot take over a sender that is still talking. Only accepted messages move a
track, so rejected ones never refresh a sender's staleness.

What it does not stop: a forger who stays within the gate (a pose within a few centimetres
of the true one), or one who takes over a sender that really went silent. Only
authentication stops those (docs/RELIABILITY.md).
"""

from collections import Counter
from dataclasses import dataclass
import math

import numpy as np

from omni_robot.kinematics import wrap_angle
from omni_robot.ros_params import ParamSpec


@dataclass(frozen=True)
class GateSettings:
    """Limits of the plausibility gate; see the module docstring.

    Parameters
    ----------
    speed_limit : float
        Fastest the sender can move (m/s). Default 2.5: the default robot's wheels give at
        most 2.16 m/s (eq. 13 at 30 rad/s), plus 15 %.
    rate_limit : float
        Fastest the sender can turn (rad/s). Default 7: the wheels give 6.1 rad/s.
    position_margin : float
        Position slack (m) on top of ``speed_limit * dt``: measurement noise of the
        broadcast estimate (default 0.05, five times the noisy sensor's 1 cm).
    heading_margin : float
        Heading slack (rad) on top of ``rate_limit * dt``.
    covariance_sigmas : float
        Standard deviations of the message's own position covariance added to the margin.
    max_covariance_margin : float
        Cap (m) of the covariance term.
    future_tolerance_s : float
        How far a stamp may lie ahead of the receiver's clock (clock offset between hosts).
    reacquire_count : int
        Consecutive mutually consistent messages that (re-)acquire a sender (>= 1).
    track_timeout_s : float
        A track older than this (s, by stamp) is lost; the sender is acquired anew.
    """

    speed_limit: float = 2.5
    rate_limit: float = 7.0
    position_margin: float = 0.05
    heading_margin: float = 0.1
    covariance_sigmas: float = 3.0
    max_covariance_margin: float = 0.1
    future_tolerance_s: float = 0.05
    reacquire_count: int = 5
    track_timeout_s: float = 0.5

    def __post_init__(self):
        for name in ('speed_limit', 'rate_limit', 'track_timeout_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'gate {name} must be finite and > 0, got {value!r}')
        for name in ('position_margin', 'heading_margin', 'covariance_sigmas',
                     'max_covariance_margin', 'future_tolerance_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'gate {name} must be finite and >= 0, got {value!r}')
        if not (isinstance(self.reacquire_count, int) and self.reacquire_count >= 1):
            raise ValueError(f'gate reacquire_count must be an integer >= 1, '
                             f'got {self.reacquire_count!r}')


def _gate_spec(name, default, description, value_range):
    return ParamSpec(name, default, f'Plausibility gate: {description}', value_range,
                     read_only=True)


#: Node parameters of the gate (prefix ``gate_``), shared by every subscriber of robot state.
GATE_PARAMETERS = [
    _gate_spec('gate_speed_limit', GateSettings.speed_limit,
               'fastest a robot can move (m/s)', (1e-3, 1e3)),
    _gate_spec('gate_rate_limit', GateSettings.rate_limit,
               'fastest a robot can turn (rad/s)', (1e-3, 1e3)),
    _gate_spec('gate_position_margin', GateSettings.position_margin,
               'position slack on top of speed x dt (m)', (0.0, 100.0)),
    _gate_spec('gate_heading_margin', GateSettings.heading_margin,
               'heading slack on top of rate x dt (rad)', (0.0, 10.0)),
    _gate_spec('gate_covariance_sigmas', GateSettings.covariance_sigmas,
               "standard deviations of the message's covariance added to the margin",
               (0.0, 100.0)),
    _gate_spec('gate_max_covariance_margin', GateSettings.max_covariance_margin,
               'cap of the covariance margin (m)', (0.0, 100.0)),
    _gate_spec('gate_future_tolerance', GateSettings.future_tolerance_s,
               "how far a stamp may lie ahead of this node's clock (s)", (0.0, 60.0)),
    _gate_spec('gate_reacquire_count', GateSettings.reacquire_count,
               'consecutive consistent messages that (re-)acquire a sender', (1, 1000)),
    _gate_spec('gate_track_timeout', GateSettings.track_timeout_s,
               "a sender's track older than this is lost (s)", (1e-3, 600.0)),
]


def gate_settings_from_parameters(values, speed_limit=None, rate_limit=None):
    """:class:`GateSettings` from a node's ``gate_*`` parameter values.

    ``speed_limit`` and ``rate_limit`` replace the ``gate_`` ones for a node that already has
    its own limits (the robot's reference limits).
    """
    return GateSettings(
        speed_limit=values['gate_speed_limit'] if speed_limit is None else speed_limit,
        rate_limit=values['gate_rate_limit'] if rate_limit is None else rate_limit,
        position_margin=values['gate_position_margin'],
        heading_margin=values['gate_heading_margin'],
        covariance_sigmas=values['gate_covariance_sigmas'],
        max_covariance_margin=values['gate_max_covariance_margin'],
        future_tolerance_s=values['gate_future_tolerance'],
        reacquire_count=values['gate_reacquire_count'],
        track_timeout_s=values['gate_track_timeout'])


@dataclass
class _Track:
    """A sender's last accepted (or, for a candidate, last consistent) state."""

    stamp_s: float
    pose: np.ndarray
    velocity: np.ndarray
    received_s: float
    first_received_s: float = 0.0
    count: int = 1
    earlier: tuple = ()


@dataclass(frozen=True)
class Verdict:
    """The gate's decision on one message.

    ``reason`` is None when accepted; ``acquired`` is True when this message (re-)acquired
    the sender (its history before is not continuous with what follows), and then
    ``earlier`` holds the ``(stamp_s, pose, velocity)`` of the consistent messages that
    were refused while acquiring (an observer may record them now).
    """

    accepted: bool
    reason: str = None
    acquired: bool = False
    earlier: tuple = ()


#: The verdict on a message that fits its sender's track (frozen: one for all).
_ACCEPTED = Verdict(True)


class PlausibilityGate:
    """Per-sender plausibility gate; see the module docstring.

    Parameters
    ----------
    settings : GateSettings
    """

    def __init__(self, settings=GateSettings()):
        self.settings = settings
        self.tracks = {}
        self.candidates = {}
        self.rejected = Counter()
        self.acquisitions = Counter()

    def stamp(self, sender):
        """Stamp (s) of ``sender``'s last accepted message, or None."""
        track = self.tracks.get(sender)
        return None if track is None else track.stamp_s

    def _margin(self, position_sigma):
        s = self.settings
        return s.position_margin + min(s.covariance_sigmas * position_sigma,
                                       s.max_covariance_margin)

    def _fits(self, track, stamp_s, pose, position_sigma):
        """Whether ``pose`` at ``stamp_s`` is reachable from ``track`` (0 < dt <= timeout)."""
        s = self.settings
        dt = stamp_s - track.stamp_s
        if not 0.0 < dt <= s.track_timeout_s:
            return False
        # predict_pose's arithmetic in floats: every message of every sender passes here.
        (x, y, heading), (vx, vy, rate) = track.pose.tolist(), track.velocity.tolist()
        distance = math.hypot(pose[0] - (x + dt * vx), pose[1] - (y + dt * vy))
        turn = abs(wrap_angle(pose[2] - wrap_angle(heading + dt * rate)))
        return (distance <= s.speed_limit * dt + self._margin(position_sigma)
                and turn <= s.rate_limit * dt + s.heading_margin)

    def check(self, sender, stamp_s, pose, velocity, now_s, position_sigma=0.0):
        """Accept or refuse one message of ``sender``; an accepted one moves its track.

        Parameters
        ----------
        sender : str
        stamp_s : float
            The message's stamp (s).
        pose, velocity : array_like, shape (3,)
            World-frame ``(x, y, theta)`` and ``(x_dot, y_dot, theta_dot)``, already
            validated as finite.
        now_s : float
            The receiver's clock (s).
        position_sigma : float
            The message's own position standard deviation (m), 0 if it has none.

        Returns
        -------
        Verdict
        """
        verdict = self._decide(sender, float(stamp_s), np.asarray(pose, dtype=float),
                               np.asarray(velocity, dtype=float), float(now_s),
                               float(position_sigma))
        if not verdict.accepted:
            self.rejected[verdict.reason] += 1
        elif verdict.acquired:
            self.acquisitions[sender] += 1
        return verdict

    def _decide(self, sender, stamp_s, pose, velocity, now_s, position_sigma):
        s = self.settings
        if stamp_s <= 0.0:
            return Verdict(False, 'zero_stamp')
        if stamp_s > now_s + s.future_tolerance_s:
            return Verdict(False, 'future_stamp')
        if math.hypot(velocity[0], velocity[1]) > s.speed_limit \
                or abs(velocity[2]) > s.rate_limit:
            return Verdict(False, 'implausible_velocity')
        track = self.tracks.get(sender)
        if track is not None and now_s < track.received_s:
            # The receiver's clock jumped back (a replayed bag looping): nothing it measured
            # before holds, so the sender is acquired anew.
            del self.tracks[sender]
            track = None
            self.candidates.pop(sender, None)
        if track is not None:
            age = stamp_s - track.stamp_s
            if self._fits(track, stamp_s, pose, position_sigma):
                self.tracks[sender] = _Track(stamp_s, pose, velocity, now_s)
                return _ACCEPTED
            if -s.track_timeout_s <= age <= 0.0:
                return Verdict(False, 'out_of_order')
        return self._candidate(sender, track, stamp_s, pose, velocity, now_s, position_sigma)

    def _candidate(self, sender, track, stamp_s, pose, velocity, now_s, position_sigma):
        """Grow (or restart) the sender's candidate track; promote it after K messages."""
        candidate = self.candidates.get(sender)
        if candidate is not None and self._fits(candidate, stamp_s, pose, position_sigma):
            candidate = _Track(stamp_s, pose, velocity, now_s, candidate.first_received_s,
                               candidate.count + 1, candidate.earlier + (
                                   (candidate.stamp_s, candidate.pose, candidate.velocity),))
        else:
            candidate = _Track(stamp_s, pose, velocity, now_s, now_s)
        self.candidates[sender] = candidate
        # By receive time, which a forger cannot set: the old track still received something
        # after the candidate began, so its sender is still talking.
        talking = track is not None and track.received_s >= candidate.first_received_s
        if candidate.count >= self.settings.reacquire_count and not talking:
            self.tracks[sender] = candidate
            del self.candidates[sender]
            return Verdict(True, acquired=True, earlier=candidate.earlier)
        lost = track is None or abs(stamp_s - track.stamp_s) > self.settings.track_timeout_s
        return Verdict(False, 'acquiring' if lost else 'implausible_jump')
