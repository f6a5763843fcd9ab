"""A faulty network link for fault injection: drop, fixed delay, jitter, reordering.

Pure core (numpy). Same-host Fast DDS goes through shared memory, where
``tc netem`` on ``lo`` has no effect, so faults are injected in the application:
the fault relay node passes every broadcast message through a :class:`FaultyLink`.

Each message offered at time ``t`` is dropped with probability ``drop``;
otherwise it becomes due at ``t + delay + U(0, jitter)``. Without ``reorder``
the link is FIFO (a message never overtakes an earlier one: its due time is
at least the previous due time), so jitter only bunches messages; with
``reorder`` each message keeps its own due time and jitter reorders them.
"""

from dataclasses import dataclass
import heapq
import math


class LinkFaultError(ValueError):
    """A fault setting is out of range; the message names it."""


@dataclass(frozen=True)
class LinkFaults:
    """Fault settings of a link.

    Parameters
    ----------
    drop : float
        Probability in [0, 1] that a message is lost.
    delay_s : float
        Fixed delay (s), >= 0.
    jitter_s : float
        Extra delay uniform in [0, jitter_s] (s), >= 0.
    reorder : bool
        Let jitter reorder messages (otherwise FIFO).
    """

    drop: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    reorder: bool = False

    def __post_init__(self):
        if not (math.isfinite(self.drop) and 0.0 <= self.drop <= 1.0):
            raise LinkFaultError(f'drop must be a probability in [0, 1], got {self.drop!r}')
        for name in ('delay_s', 'jitter_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise LinkFaultError(f'{name} must be a finite number >= 0, got {value!r}')

    @property
    def active(self):
        """Whether the link changes anything."""
        return self.drop > 0.0 or self.delay_s > 0.0 or self.jitter_s > 0.0


class FaultyLink:
    """Messages in, the same messages out later, some lost.

    Parameters
    ----------
    faults : LinkFaults
    rng : numpy.random.Generator
        Seeded source of the drops and the jitter.
    """

    def __init__(self, faults, rng):
        self.faults = faults
        self.rng = rng
        self.queue = []
        self.sequence = 0
        self.last_due_s = -math.inf
        self.offered = 0
        self.dropped = 0
        self.delivered = 0

    def send(self, now_s, item):
        """Offer ``item`` at ``now_s``; returns False if the link dropped it."""
        self.offered += 1
        # Both draws happen for every message, so the jitter sequence does not depend on drops.
        lost = self.rng.random() < self.faults.drop
        jitter = self.rng.uniform(0.0, self.faults.jitter_s) if self.faults.jitter_s else 0.0
        if lost:
            self.dropped += 1
            return False
        due = now_s + self.faults.delay_s + jitter
        if not self.faults.reorder:
            due = max(due, self.last_due_s)
        self.last_due_s = max(self.last_due_s, due)
        heapq.heappush(self.queue, (due, self.sequence, item))
        self.sequence += 1
        return True

    def receive(self, now_s):
        """Every item due at ``now_s``, in order of due time (then of sending)."""
        out = []
        while self.queue and self.queue[0][0] <= now_s:
            out.append(heapq.heappop(self.queue)[2])
        self.delivered += len(out)
        return out

    @property
    def queued(self):
        """Messages in flight."""
        return len(self.queue)
