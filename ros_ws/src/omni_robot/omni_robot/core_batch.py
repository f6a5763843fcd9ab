"""Several robots' cores stepped as one batch: the same equations, one numpy call each for all.

A :class:`~omni_robot.robot_core.RobotCore` step costs about the same for one robot as for a
batch of thirteen (the cores are vectorised; ``scripts/bench/robot_tick.py``: 287 against
305 us on the slow machine of 2026-12-21), so a container's robots stepped one by one pay
that cost thirteen times. :func:`step_together` steps robots whose step is the same
computation together: the same configuration (controller, plant, sensor, filter), the same
``dt``, the same hold and the same controller history (``has_previous``, which the controller
keeps for its whole batch). For each such group it stacks the robots' state (:data:`STATE`)
into one core, steps it with each robot's own noise generator (:class:`StackedNoise`: row
``k`` drawn from robot ``k``'s generator in the order and shape it would draw alone), and
writes the new state back, so every robot keeps its own :class:`RobotCore` between steps (its
node sets its gains, restarts its noise and changes its plant there as before). Each robot's
result equals its own step's (``test_core_batch.py``, rtol 1e-12).
"""

import copy
import dataclasses

import numpy as np

from omni_robot.robot_core import StepResult

#: The per-robot state of each part of a :class:`RobotCore`, in the order of :func:`_parts`.
STATE = {
    'controller': ('kp', 'ki', 'kd', 'plant_gain', 'lead', 'integral', 'previous_error'),
    'plant': ('pose', 'wheel_state', 'applied_wheel_speeds', 'velocity'),
    'filter': ('state', 'variance'),
    None: ('measurement',),  # the core itself
}
_FIELDS = tuple(STATE.values())
_RESULT_FIELDS = tuple(field.name for field in dataclasses.fields(StepResult))


class StackedNoise:
    """The draws of a batch of robots, row ``k`` from ``generators[k]`` (a robot's own
    ``numpy.random.Generator``) with the shape of one robot's draw."""

    def __init__(self, generators):
        self.generators = generators

    def normal(self, loc, scale, size):
        """As ``Generator.normal`` for a batch ``size = (robots, ...)``."""
        return np.array([g.normal(loc, scale, size[1:]) for g in self.generators])

    def standard_normal(self, size):
        """As ``Generator.standard_normal`` for a batch ``size = (robots, ...)``."""
        return np.array([g.standard_normal(size[1:]) for g in self.generators])


def _parts(core):
    """The objects of ``core`` that hold :data:`STATE`, in its order."""
    return core.controller, core.plant, core.filter, core


#: ``id(configuration) -> (configuration, the first equal one seen)``, and the latter by value.
_CANONICAL, _BY_VALUE = {}, {}


def _canonical(config):
    """The first configuration seen equal to ``config``, found by identity: hashing a nested
    frozen dataclass at every tick costs more than the step it groups."""
    entry = _CANONICAL.get(id(config))
    if entry is None or entry[0] is not config:
        entry = _CANONICAL[id(config)] = (config, _BY_VALUE.setdefault(config, config))
    return entry[1]


def _group_key(core, request):
    """Robots with equal keys make the same computation in a step (see the module doc)."""
    reference_pose, _, dt, _ = request
    return (id(_canonical(core.config)), id(_canonical(core.plant.config)), dt,
            reference_pose is None, core.controller.has_previous, np.shape(core.plant.pose))


def _stacked_core(cores, parts):
    """One core holding the state of ``cores`` (of one configuration; ``parts`` theirs)
    stacked."""
    batch = copy.copy(cores[0])
    batch.controller, batch.plant, batch.filter = (
        copy.copy(part) for part in parts[0][:3])
    for index, (target, fields) in enumerate(zip(_parts(batch), _FIELDS)):
        for field in fields:
            setattr(target, field, np.array([getattr(part[index], field) for part in parts]))
    batch.controller.batch_shape = (len(cores),)
    batch.rng = StackedNoise([core.rng for core in cores])
    batch.plant.rng = StackedNoise([core.plant.rng for core in cores])
    return batch


def _write_back(batch, cores, parts):
    """Each core's rows of the stepped ``batch``."""
    for index, (source, fields) in enumerate(zip(_parts(batch), _FIELDS)):
        for field in fields:
            for part, value in zip(parts, getattr(source, field)):
                setattr(part[index], field, value)
    for core in cores:
        core.controller.has_previous = batch.controller.has_previous


def _rows(result, count):
    """The per-robot results of a batch's :class:`StepResult`."""
    columns = []
    for name in _RESULT_FIELDS:
        value = getattr(result, name)
        columns.append(value if isinstance(value, np.ndarray) else [value] * count)
    return [StepResult(*row) for row in zip(*columns)]


def _stacked(values):
    return None if values[0] is None else np.array(values)


def step_together(cores, requests):
    """``[core.step(*request) for core, request in zip(cores, requests)]``, with the robots
    that make the same computation stepped as one batch.

    Parameters
    ----------
    cores : list of RobotCore
        One robot each (pose shape (3,)).
    requests : list of tuple
        ``(reference_pose, reference_velocity, dt, reference_acceleration)`` of each, as for
        :meth:`RobotCore.step` (``reference_pose`` None: hold).

    Returns
    -------
    list of StepResult
    """
    groups = {}
    for index, (core, request) in enumerate(zip(cores, requests)):
        groups.setdefault(_group_key(core, request), []).append(index)
    results = [None] * len(cores)
    for indices in groups.values():
        if len(indices) == 1 or np.shape(cores[indices[0]].plant.pose) != (3,):
            for index in indices:
                results[index] = cores[index].step(*requests[index])
            continue
        members = [cores[index] for index in indices]
        parts = [_parts(core) for core in members]
        batch = _stacked_core(members, parts)
        pose, velocity, dt, acceleration = zip(*(requests[index] for index in indices))
        result = batch.step(_stacked(pose), _stacked(velocity), dt[0], _stacked(acceleration))
        _write_back(batch, members, parts)
        for index, row in zip(indices, _rows(result, len(indices))):
            results[index] = row
    return results
