"""One timer for the simulated robots of a container that tick at one rate.

Each simulated robot steps its plant from a periodic timer. In a container of K robots at one
rate the K timers fire within milliseconds of each other (the nodes are built together), but
the executor runs the ticks interleaved with everything the first ticks published: each tick
then starts with the processor's caches full of other nodes' work. Measured at 25 robots in
two containers (each callback's thread CPU time, 2026-12-17): 475 us a robot tick with a timer
each; with one timer ticking the container's robots one after the other, 8 % less CPU in all
(three interleaved pairs of runs, docs/RESULTS.md).

In a container (:func:`omni_robot.sharing.share_in_container`) :func:`periodic_tick` adds a
node's tick to the group of its context, period and clock source, whose timer lives on the
group's first node and calls the ticks in the order they joined; a tick that raises does not
keep the others from theirs (:func:`~omni_robot.sharing.call_each`). Each robot still reads its
own clock at its tick and steps by its own time since its last one. What the group's first
ticks publish is taken only after its last tick, so the run script builds the leader's robot
last (``formation_broadcast.run_tools.leader_robot_last``): every follower waits for its
broadcast. Elsewhere a node gets a timer of its own.
"""

from omni_robot.sharing import call_each, shared_registry, sharing

#: ``(id(context), period, use_sim_time) -> TickGroup`` of this process, while sharing is on.
_GROUPS = shared_registry()


class TickGroup:
    """A timer on ``node`` calling every member's tick, in the order they joined."""

    def __init__(self, node, period):
        self.ticks = []
        self.timer = node.create_timer(period, self._on_timer)

    def _on_timer(self):
        call_each(self.ticks)


def periodic_tick(node, period, tick):
    """Call ``tick()`` every ``period`` s on ``node``'s clock; returns the rclpy timer.

    In a container the timer is the one of ``node``'s group (see the module docstring), else
    the node's own.
    """
    if not sharing():
        return node.create_timer(period, tick)
    key = (id(node.context), period, node.get_parameter('use_sim_time').value)
    group = _GROUPS.get(key)
    if group is None:
        group = _GROUPS[key] = TickGroup(node, period)
    group.ticks.append(tick)
    return group.timer
