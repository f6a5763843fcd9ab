"""Predicting a robot's broadcast forward over the network delay.

Pure core (numpy). A follower sees the leader as it was one hop ago; at 100 ms
of delay on the paper's circle, moving the pose forward with the stamped twist
alone still leaves the feedforward velocity pointing where the leader went
100 ms ago (0.035 rad, 21 mm/s at 0.61 m/s), which the follower's PID turns into
millimetres of error. :class:`BroadcastPredictor` adds the acceleration, the
least-squares slope of the broadcast linear velocity over the last
``window_s`` seconds:

    v(t0 + tau) = v0 + a tau,    p(t0 + tau) = p0 + v0 tau + a tau^2 / 2,

(the heading moves with the broadcast turn rate, as in ``predict_pose``), with
``v0`` the broadcast velocity moved from mid-step to the stamp (:meth:`predict`). A
broadcast older than the newest one (reordered by the network) is ignored. The
acceleration is only fitted over a history spanning at least half the window (a
gap or a restart leaves too few points for a slope) and is clipped to
``max_acceleration``: a commanded velocity can jump, a robot cannot.
"""

from collections import deque
import math

import numpy as np

from omni_robot.kinematics import wrap_angle

#: Fits of a velocity history, shared by the predictors of a process: the followers of a
#: container predict one leader from the same broadcasts, each from its own copy of the
#: history (12 predictors adding and predicting one broadcast of a 16-entry history: 250 us
#: with a fit each, 164-169 us sharing them; one-off timeit, 2026-12-21).
#: ``(kind, settings, history) -> fit``; emptied when full (a dozen entries are in use).
_SHARED_FITS = {}
SHARED_FITS_LIMIT = 256


def _shared_fit(key, fit):
    """``fit()``, computed once for every predictor whose ``key`` (its history and the
    settings the fit reads) is equal."""
    value = _SHARED_FITS.get(key)
    if value is None:
        if len(_SHARED_FITS) >= SHARED_FITS_LIMIT:
            _SHARED_FITS.clear()
        value = _SHARED_FITS[key] = fit()
    return value


class BroadcastPredictor:
    """One robot's latest broadcast, with its velocity history for the acceleration.

    Parameters
    ----------
    window_s : float
        Length of the velocity history fitted for the acceleration (s); 0 turns
        the acceleration off (constant-velocity prediction).
    max_acceleration : float
        Largest acceleration magnitude used (m/s^2).
    """

    def __init__(self, window_s=0.3, max_acceleration=3.0):
        if not window_s >= 0.0:
            raise ValueError(f'acceleration window must be >= 0 s, got {window_s!r}')
        if not max_acceleration >= 0.0:
            raise ValueError(f'max_acceleration must be >= 0, got {max_acceleration!r}')
        self.window_s = float(window_s)
        self.max_acceleration = float(max_acceleration)
        self.history = deque()
        self.latest = None
        self._acceleration = self._half_period = None  # fitted from the history, once
        self.out_of_order = 0

    @property
    def stamp(self):
        """Stamp (s) of the newest broadcast, or None."""
        return None if self.latest is None else self.latest[2]

    def add(self, pose, velocity, stamp_s):
        """Record a broadcast; returns False (and counts it) if older than the newest."""
        if self.latest is not None and stamp_s <= self.latest[2]:
            self.out_of_order += 1
            return False
        pose = np.asarray(pose, dtype=float)
        velocity = np.asarray(velocity, dtype=float)
        self.latest = (pose, velocity, stamp_s)
        self._acceleration = self._half_period = None
        self._latest_floats = (tuple(pose.tolist()), tuple(velocity.tolist()))
        self.history.append((stamp_s, self._latest_floats[1][:2]))
        while self.history and self.history[0][0] < stamp_s - self.window_s:
            self.history.popleft()
        return True

    def acceleration(self):
        """Least-squares slope of the linear velocity over the window (m/s^2), shape (2,),
        clipped to ``max_acceleration``; zero over a history shorter than half the window."""
        return np.array(self._acceleration_xy())

    def _acceleration_xy(self):
        """:meth:`acceleration` as two floats (fitted once per broadcast)."""
        if self._acceleration is None:
            self._acceleration = _shared_fit(
                ('acceleration', self.window_s, self.max_acceleration, tuple(self.history)),
                self._fit_acceleration)
        return self._acceleration

    def _fit_acceleration(self):
        if len(self.history) < 3 or \
                self.history[-1][0] - self.history[0][0] < 0.5 * self.window_s:
            return 0.0, 0.0
        # A dozen points a call, for every follower's every tick: Python sums, not numpy.
        count = len(self.history)
        t_mean = sum(h[0] for h in self.history) / count
        vx_mean = sum(h[1][0] for h in self.history) / count
        vy_mean = sum(h[1][1] for h in self.history) / count
        spread = slope_x = slope_y = 0.0
        for stamp, velocity in self.history:
            dt = stamp - t_mean
            spread += dt * dt
            slope_x += dt * (velocity[0] - vx_mean)
            slope_y += dt * (velocity[1] - vy_mean)
        slope_x, slope_y = slope_x / spread, slope_y / spread
        magnitude = math.hypot(slope_x, slope_y)
        if magnitude > self.max_acceleration:
            scale = self.max_acceleration / magnitude
            slope_x, slope_y = slope_x * scale, slope_y * scale
        return slope_x, slope_y

    def half_period(self):
        """Half the broadcaster's step (s): the median stamp spacing of the history / 2, or 0
        with fewer than three broadcasts."""
        if self._half_period is None:
            self._half_period = _shared_fit(('half_period', tuple(self.history)),
                                            self._median_half_spacing)
        return self._half_period

    def _median_half_spacing(self):
        if len(self.history) < 3:
            return 0.0
        stamps = [h[0] for h in self.history]
        # A dozen spacings: sorted in Python, ~10x cheaper than np.median on a follower's tick.
        spacings = sorted(b - a for a, b in zip(stamps, stamps[1:]))
        middle = len(spacings) // 2
        median = spacings[middle] if len(spacings) % 2 else \
            0.5 * (spacings[middle - 1] + spacings[middle])
        return 0.5 * median

    def half_step(self):
        """Half the step that ended at the newest stamp (s): half the spacing of the two
        newest stamps, or :meth:`half_period` when that spacing exceeds 1.5 median spacings
        (broadcasts lost in between: the robot's last step was a usual one)."""
        half = self.half_period()
        if half == 0.0:
            return 0.0
        last = self.history[-1][0] - self.history[-2][0]
        return 0.5 * last if last <= 3.0 * half else half

    def predict(self, now_s, max_horizon_s):
        """Pose and velocity at ``now_s``, horizon clipped to ``[0, max_horizon_s]``.

        The broadcast velocity is the one the robot applied over the step that ended at the
        stamp, i.e. its velocity half a step earlier; with the acceleration it is moved to the
        stamp first (``v0 = v + a dt / 2``, ``dt`` that step: :meth:`half_step`). Without
        that, the path turns ``omega dt / 2`` too little: 0.22 mm across track after 100 ms on
        the paper's circle. With the median step instead of the last one, a base whose ticks
        jitter by ``delta`` moves it by ``a delta / 2`` too much or too little (0.5 ms of tick
        jitter, 0.05 mm/s on that circle), and the follower's reference velocity jitters with it.

        Returns
        -------
        tuple of numpy.ndarray
            ``(pose, velocity)``, each shape (3,).
        """
        _, _, stamp = self.latest
        (x, y, heading), (vx, vy, rate) = self._latest_floats
        tau = min(max(now_s - stamp, 0.0), max_horizon_s)
        # Floats, not three-element arrays: every follower predicts its leader every tick.
        ax, ay = self._acceleration_xy() if self.window_s > 0.0 else (0.0, 0.0)
        half_step = self.half_step()
        vx, vy = vx + ax * half_step, vy + ay * half_step
        predicted = np.array([x + tau * vx + 0.5 * ax * tau * tau,
                              y + tau * vy + 0.5 * ay * tau * tau,
                              wrap_angle(heading + tau * rate)])
        return predicted, np.array([vx + ax * tau, vy + ay * tau, rate])
