"""Simulated time: a clock that has not started, a clock that jumped back, and a cheap reading.

Pure core. Under ``use_sim_time:=true`` a node's clock reads 0 until the first ``/clock``
message, and a replayed bag that loops makes it jump back by the bag's length. Every node
that keeps state ordered by stamps (the followers' broadcasts, the tuner's pairs, the
monitor's series, the trajectory's origin) skips its ticks while the clock reads 0 and
clears that state when :class:`ClockJumpDetector` says the clock went back.
"""


class ClockJumpDetector:
    """Says when a clock went back by more than ``tolerance_s`` since the last reading.

    Parameters
    ----------
    tolerance_s : float
        Backward steps up to this size (s) are not jumps (none happen on a steady clock).
    """

    def __init__(self, tolerance_s=0.5):
        if not tolerance_s >= 0.0:
            raise ValueError(f'tolerance_s must be >= 0, got {tolerance_s!r}')
        self.tolerance_s = float(tolerance_s)
        self.latest_s = None
        self.jumps = 0

    def jumped_back(self, now_s):
        """Record ``now_s``; the size (s, > 0) of the backward jump to it, or 0."""
        previous, self.latest_s = self.latest_s, now_s
        if previous is not None and now_s < previous - self.tolerance_s:
            self.jumps += 1
            return previous - now_s
        return 0.0


def clock_started(now_ns):
    """Whether a node's clock has started (a simulated clock reads 0 before ``/clock``)."""
    return now_ns > 0


def read_clock_ns(clock):
    """``clock.now().nanoseconds`` of an ``rclpy.clock.Clock`` without building its ``Time``
    (2 us against 6 in a tight loop): what a node reads for every message it gates. Simulated
    time included: the clock's handle is what ``Clock.now`` itself reads."""
    handle = clock.handle
    with handle:
        return handle.get_now().nanoseconds
