"""Robots stepped as one batch (omni_robot.core_batch) give each robot its own step's numbers."""

import dataclasses

import numpy as np

from omni_robot.core_batch import STATE, step_together
from omni_robot.plant import PlantConfig
from omni_robot.robot_core import RobotConfig, RobotCore

NOISY = RobotConfig(plant=PlantConfig(wheel_speed_noise_std=0.05, motor_time_constant=0.05))
STARTS = [(0.0, 0.0, 0.0), (1.0, -0.5, 0.3), (-1.0, 0.5, -2.0), (0.2, 0.1, 3.0)]


def twins(config=NOISY):
    """The same four robots twice: one set to step alone, one to step together."""
    def make():
        return [RobotCore(config, np.array(start), np.random.default_rng(seed))
                for seed, start in enumerate(STARTS)]
    return make(), make()


def request(k, robot, tick):
    """A moving reference, none (hold) for robot 0 before tick 3, for robot 3 at tick 5."""
    if (robot == 0 and tick < 3) or (robot == 3 and tick == 5):
        return None, None, 0.02, None
    t = 0.02 * tick
    pose = np.array([0.3 * t + 0.1 * robot, 0.2 * np.sin(t), 0.1 * t])
    return pose, np.array([0.3, 0.2 * np.cos(t), 0.1]), 0.02, np.array([0.0, -0.2 * np.sin(t), 0])


def assert_same(alone, together):
    for a, b in zip(alone, together):
        for field in dataclasses.fields(a):
            np.testing.assert_allclose(getattr(b, field.name), getattr(a, field.name),
                                       rtol=1e-12, atol=1e-15, err_msg=field.name)


def assert_same_state(alone, together):
    for a, b in zip(alone, together):
        for part, fields in STATE.items():
            for field in fields:
                np.testing.assert_allclose(getattr(b if part is None else getattr(b, part), field),
                                           getattr(a if part is None else getattr(a, part), field),
                                           rtol=1e-12, atol=1e-15, err_msg=f'{part}.{field}')
        assert a.controller.has_previous == b.controller.has_previous


def test_a_batch_steps_every_robot_as_it_would_step_alone(monkeypatch):
    alone, together = twins()
    batches, step = [], RobotCore.step

    def counted(core, *args):
        batches.append(np.shape(core.plant.pose)[:-1])
        return step(core, *args)
    for tick in range(12):
        if tick == 4:  # one robot's new gains, another's noise restarted
            for cores in (alone, together):
                cores[1].controller.set_gains((6.0, 5.0, 4.0), (0.2, 0.2, 0.2), (0.1, 0.0, 0.1))
                cores[2].restart_noise(np.random.default_rng(99))
        requests = [request(k, robot, tick) for robot, k in enumerate(range(4))]
        expected = [core.step(*r) for core, r in zip(alone, requests)]
        monkeypatch.setattr(RobotCore, 'step', counted)
        assert_same(expected, step_together(together, requests))
        monkeypatch.setattr(RobotCore, 'step', step)
    assert_same_state(alone, together)
    # Robot 0 alone while it holds and on its first step after (no previous error), the
    # three others together; all four; robot 3 alone while it holds and after; all four.
    assert batches == [(), (3,)] * 4 + [(4,)] + [(3,), ()] * 2 + [(4,)] * 5


def test_robots_of_another_configuration_or_dt_step_alone_with_the_same_result():
    alone, together = twins()
    other = dataclasses.replace(NOISY, kf_measurement_variance=(4e-4, 4e-4, 4e-4))
    for cores in (alone, together):
        cores[3] = RobotCore(other, np.array(STARTS[3]), np.random.default_rng(3))
    for tick in range(6):
        requests = [request(0, robot, tick) for robot in range(4)]
        requests[2] = (*requests[2][:2], 0.021, requests[2][3])  # a late tick
        expected = [core.step(*r) for core, r in zip(alone, requests)]
        assert_same(expected, step_together(together, requests))
    assert_same_state(alone, together)


def test_state_names_everything_a_step_changes():
    """A new per-robot array in a core's parts must join STATE, or batches would drop it."""
    core = RobotCore(NOISY, np.array(STARTS[1]), np.random.default_rng(1))
    parts = {'controller': core.controller, 'plant': core.plant, 'filter': core.filter,
             None: core}

    def arrays():
        return {(name, field): value for name, part in parts.items()
                for field, value in vars(part).items() if isinstance(value, np.ndarray)}
    core.controller.set_gains((6.0, 5.0, 4.0), (0.2, 0.2, 0.2), (0.1, 0.0, 0.1))
    before = {key: (value, value.copy()) for key, value in arrays().items()}
    for tick in range(3):
        core.step(*request(0, 1, tick))
    changed = {key for key, value in arrays().items() if key not in before
               or value is not before[key][0] or not np.array_equal(value, before[key][1])}
    declared = {(name, field) for name, fields in STATE.items() for field in fields}
    assert changed <= declared, changed - declared
    assert {('controller', 'integral'), ('plant', 'pose'), ('filter', 'state')} <= changed
