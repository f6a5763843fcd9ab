"""Leader handover: who leads the formation when the leader falls silent.

Pure core. Every follower runs its own :class:`LeaderSuccession` on the same
broadcast with the same configuration, so they all reach the same decision
without talking to each other:

* the leader is the original one until its latest broadcast is older than
  ``handover_timeout``; then it is the first robot of ``successors`` whose
  broadcast is fresh (age within ``handover_timeout``), in the listed order;
* a successor that falls silent in turn is replaced the same way, by the
  next fresh robot of the list (the original leader included when fresh);
* when the original leader is heard again, ``on_return='resume'`` gives it
  the lead back (the successor returns to its slot) and ``'stay'`` keeps the
  successor leading.

A robot that was never heard never becomes leader. A leader that was never
heard counts as heard at ``started_s + startup_grace_s`` (start-up and DDS
discovery are not faults, but a follower restarted after its leader died must
still find the new one).
"""

from dataclasses import dataclass

RETURN_POLICIES = ('resume', 'stay')


class HandoverConfigError(ValueError):
    """Inconsistent handover parameters; the message names the parameter."""


@dataclass(frozen=True)
class LeaderChange:
    """One change of leader, for logs, diagnostics and the bag."""

    time_s: float
    previous: str
    leader: str
    reason: str

    def describe(self):
        """One line: ``'<previous> -> <leader> (<reason>) at <time> s'``."""
        return f'{self.previous} -> {self.leader} ({self.reason}) at {self.time_s:.3f} s'


class LeaderSuccession:
    """Deterministic choice of the formation's leader from broadcast ages.

    Parameters
    ----------
    original : str
        The configured leader.
    successors : sequence of str
        Robots that may take over, in order of precedence. Empty disables handover.
    handover_timeout : float
        Silence (s, by broadcast stamp) after which the leader is replaced.
    on_return : str
        ``'resume'`` or ``'stay'`` (see the module docstring).
    started_s : float, optional
        When the observer started; None: a never-heard leader is never replaced.
    startup_grace_s : float
        Time after ``started_s`` that a never-heard leader counts as last heard.
    """

    def __init__(self, original, successors, handover_timeout, on_return='resume',
                 started_s=None, startup_grace_s=5.0):
        if on_return not in RETURN_POLICIES:
            raise HandoverConfigError(
                f'leader_return must be one of {RETURN_POLICIES}, got {on_return!r}')
        if not handover_timeout > 0.0:
            raise HandoverConfigError(f'handover_timeout must be > 0, got {handover_timeout!r}')
        successors = [s for s in successors if s]
        if original in successors:
            raise HandoverConfigError(f'successors must not name the leader {original!r}')
        if len(set(successors)) != len(successors):
            raise HandoverConfigError(f'successors has duplicates: {successors}')
        self.original = original
        self.successors = successors
        self.handover_timeout = float(handover_timeout)
        self.on_return = on_return
        self.leader = original
        self.changes = []
        self.startup_grace_s = float(startup_grace_s)
        self.assumed_heard_s = None
        if started_s is not None:
            self.start(started_s)

    def start(self, started_s):
        """Count a never-heard leader as heard at ``started_s + startup_grace_s`` (a node
        under simulated time calls this at its clock's first reading, not at construction)."""
        self.assumed_heard_s = started_s + self.startup_grace_s

    def _fresh(self, name, now_s, last_heard):
        stamp = last_heard.get(name)
        return stamp is not None and now_s - stamp <= self.handover_timeout

    def update(self, now_s, last_heard):
        """The leader at ``now_s`` given the latest broadcast stamp of each robot.

        Parameters
        ----------
        now_s : float
            Clock time (s).
        last_heard : mapping of str to float
            Latest broadcast stamp (s) per robot name.

        Returns
        -------
        LeaderChange or None
            The change made by this call, if any (also appended to ``changes``).
        """
        if not self.successors:
            return None
        if self.leader != self.original and self.on_return == 'resume' \
                and self._fresh(self.original, now_s, last_heard):
            return self._change(now_s, self.original, 'leader is back')
        last = last_heard.get(self.leader)
        if last is None and self.leader == self.original:
            last = self.assumed_heard_s
        if last is None or now_s - last <= self.handover_timeout:
            return None
        age = now_s - last
        for candidate in [self.original] + self.successors:
            if candidate != self.leader and self._fresh(candidate, now_s, last_heard):
                if candidate == self.original and self.on_return == 'stay':
                    continue
                return self._change(now_s, candidate, f'{self.leader} silent for {age:.2f} s')
        return None

    def _change(self, now_s, leader, reason):
        change = LeaderChange(now_s, self.leader, leader, reason)
        self.leader = leader
        self.changes.append(change)
        return change
