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
group's first node. At each timer call the group reads that node's clock once for all its
members, then runs every member's tick in the order they joined; a tick that raises does not
keep the others from theirs (the first error is raised after them all). A robot's tick given
as ``steps`` (a generator, :meth:`omni_robot.robot_node.RobotNode.tick_steps`) yields its
core and the step's inputs and gets the result back: the group steps its robots' cores
together (:func:`omni_robot.core_batch.step_together`: robots of one configuration, ``dt``
and hold as one batch), then each robot publishes; the container's in-process readers of
what they published (its broadcast hub: :mod:`omni_robot.broadcast_hub`) read it once they all
have. Each robot steps by its own time since its last tick, on the group's clock reading.
Every robot's state is that of the group's one clock reading. So the robot every follower
waits for, the leader, ticks after the batch with a clock reading and a step of its own (the
robot node's ``tick_last``, which the run script sets for it): its broadcast then carries the
latest state of the container's robots, and is read within its publish. In the batch, stamped
at the start of the group's tick, the hop from its broadcast to the followers' references
inside one container was 1.24-1.72 times the one across processes at the median (2026-12-21,
``scripts/bench/formation_hop.py``, all through DDS); after it, 0.84-1.31 times in six
repeats; read in process, 0.40-0.67 times in nine (docs/RESULTS.md, "Containers ... tenth
session"). On a timer of its own the hop was short too, but at 25 robots its broadcast, and
the followers' work it starts, then fell at any point of the group's period: 10.7-18.7 % of
the ticks were missed (one-off runs). Elsewhere a node gets a timer of its own.
"""

import functools

from omni_robot.core_batch import step_together
from omni_robot.sharing import call_each, in_process_held, shared_registry, sharing

#: ``(id(context), period, use_sim_time) -> TickGroup`` of this process, while sharing is on.
_GROUPS = shared_registry()


class TickGroup:
    """A timer on ``node`` running every member's tick, in the order they joined."""

    def __init__(self, node, period):
        self.node = node
        self.members = []
        self.after = []  # ticks run after the batch, each with its own clock reading and step
        self.timer = node.create_timer(period, self._on_timer)

    def _on_timer(self):
        now = self.node.get_clock().now()
        failure, pending = None, []
        for steps in self.members:
            try:
                generator = steps(now)
                pending.append((generator, *next(generator)))
            except StopIteration:
                pass
            except Exception as error:  # noqa: BLE001 - re-raised below
                failure = failure or error
        results = step_together([core for _, core, _ in pending],
                                [request for _, _, request in pending])
        finishes = [functools.partial(finish, generator, result)
                    for (generator, _, _), result in zip(pending, results)]
        try:
            call_each([functools.partial(publish_then_read, finishes), *self.after])
        except Exception as error:  # noqa: BLE001 - the first failure of the tick is raised
            failure = failure or error
        if failure is not None:
            raise failure


def publish_then_read(finishes):
    """Run the batch's ``finishes`` (their robots publish), then the in-process reads of what
    they published (:func:`omni_robot.sharing.in_process_held`)."""
    with in_process_held():
        call_each(finishes)


def finish(generator, result):
    """Send a tick generator its step's result and let it end."""
    try:
        generator.send(result)
    except StopIteration:
        return
    raise RuntimeError('a tick generator must yield once')


def run_alone(steps, now):
    """One tick of ``steps(now)`` (see the module doc) with its own core's step."""
    generator = steps(now)
    try:
        core, request = next(generator)
    except StopIteration:
        return
    finish(generator, core.step(*request))


def _plain(tick):
    """A tick without a step, as a member of a group."""
    def steps(_now):
        tick()
        yield from ()
    return steps


def periodic_tick(node, period, tick, steps=None, last=False):
    """Call ``tick()`` every ``period`` s on ``node``'s clock; returns the rclpy timer.

    In a container the timer is the one of ``node``'s group (see the module docstring), which
    runs ``steps(now)`` instead of ``tick`` when it is given, or with ``last`` runs ``tick()``
    after the group's batch; else the node's own.
    """
    if not sharing():
        return node.create_timer(period, tick)
    key = (id(node.context), period, node.get_parameter('use_sim_time').value)
    group = _GROUPS.get(key)
    if group is None:
        group = _GROUPS[key] = TickGroup(node, period)
    if last:
        group.after.append(tick)
    else:
        group.members.append(steps or _plain(tick))
    return group.timer
