import numpy as np
import pytest

from gakf_tuner.adapter import AdapterError, GainAdapter
from gakf_tuner.training import Encoding


def parameters(seed=0, **changes):
    genes = Encoding().random(np.random.default_rng(seed), 1)[0]
    p = Encoding().decode(genes)
    from dataclasses import replace
    return replace(p, **changes)


def test_first_step_only_records_and_keeps_the_initial_gains():
    p = parameters()
    adapter = GainAdapter(p)
    gains = adapter.step((0, 0, 0), (0.1, 0, 0), (1, 0, 0), 0.02)
    np.testing.assert_array_equal(gains, np.stack([p.kp, p.ki, p.kd]))


def test_a_persistent_error_with_positive_sensitivity_raises_kp():
    p = parameters(kp=np.array([2.0, 2.0, 2.0]), eta_gains=np.array([50.0, 0.0, 0.0]))
    adapter = GainAdapter(p)
    pose = np.zeros(3)
    for _ in range(200):  # the robot moves at 0.8 u but lags a reference 5 cm ahead in x
        command = np.array([0.5, 0.0, 0.0])
        pose = pose + 0.02 * 0.8 * command
        adapter.step(pose, command, pose + (0.05, 0.0, 0.0), 0.02)
    assert adapter.kp[0] > 2.0
    np.testing.assert_array_equal(adapter.kp[1:], 2.0)  # no error on y and theta: no change
    np.testing.assert_array_equal(adapter.ki, p.ki)


def test_gains_stay_within_bounds_under_huge_errors():
    p = parameters(eta_gains=np.array([1e6, 1e6, 1e6]))
    adapter = GainAdapter(p)
    rng = np.random.default_rng(1)
    for _ in range(100):
        adapter.step(rng.normal(size=3), rng.normal(size=3), 50 * rng.normal(size=3), 0.02)
        for gain, name in zip((adapter.kp, adapter.ki, adapter.kd), ('kp', 'ki', 'kd')):
            lo, hi = p.bounds[name]
            assert np.all((gain >= lo) & (gain <= hi))


def test_adaptation_off_keeps_the_gains():
    p = parameters()
    adapter = GainAdapter(p, adapt=False)
    rng = np.random.default_rng(2)
    for _ in range(50):
        adapter.step(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), 0.02)
    np.testing.assert_array_equal(adapter.kp, p.kp)


DIVERGING = pytest.mark.filterwarnings('ignore:overflow:RuntimeWarning',
                                       'ignore:invalid value:RuntimeWarning')


@DIVERGING
def test_divergence_guard_resets_and_counts():
    p = parameters()
    adapter = GainAdapter(p)
    adapter.step((0, 0, 0), (0, 0, 0), (0, 0, 0), 0.02)
    adapter.step((1e300, 0, 0), (1e300, 0, 0), (0, 0, 0), 0.02)
    assert adapter.resets == 1
    np.testing.assert_array_equal(adapter.network.weights, p.weights)
    np.testing.assert_array_equal(adapter.kp, p.kp)


@DIVERGING
def test_batched_guard_resets_only_the_diverged_individual():
    genes = Encoding().random(np.random.default_rng(3), 2)
    p = Encoding().decode(genes)
    adapter = GainAdapter(p)
    adapter.step(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), 0.02)
    adapter.step([[1e300, 0, 0], [0.01, 0, 0]], [[1e300, 0, 0], [0.5, 0, 0]],
                 np.zeros((2, 3)), 0.02)
    assert adapter.resets == 1
    np.testing.assert_array_equal(adapter.network.weights[0], p.weights[0])
    assert not np.array_equal(adapter.network.weights[1], p.weights[1])


def test_validation_names_the_field():
    with pytest.raises(AdapterError, match=r'kp \[30.0, 1.0, 1.0\] outside bounds.kp'):
        GainAdapter(parameters(kp=np.array([30.0, 1.0, 1.0])))
    with pytest.raises(AdapterError, match='widths must be > 0'):
        GainAdapter(parameters(widths=np.zeros((3, 5))))
    with pytest.raises(AdapterError, match='bounds.kd must be ordered'):
        GainAdapter(parameters(bounds={'kp': (0.5, 20), 'ki': (0, 5), 'kd': (1.0, 0.0)}))
    with pytest.raises(AdapterError, match='eta_gains must be 3 finite values >= 0'):
        GainAdapter(parameters(eta_gains=np.array([1.0, -1.0, 1.0])))


@DIVERGING
def test_a_reset_in_a_batch_leaves_the_others_as_if_they_ran_alone():
    # The momentum memory of eq. 9 belongs to each individual: a reset of one must not touch it.
    genes = Encoding().random(np.random.default_rng(3), 2)
    batch = GainAdapter(Encoding().decode(genes))
    alone = GainAdapter(Encoding().decode(genes[1]))
    rng = np.random.default_rng(4)
    samples = [rng.normal(0.0, 0.1, (3, 3)) for _ in range(6)]
    for k, (pose, command, reference) in enumerate(samples):
        diverging = 1e300 if k == 3 else 0.0
        batch.step([pose + diverging, pose], [command + diverging, command],
                   [reference, reference], 0.02)
        alone.step(pose, command, reference, 0.02)
    assert batch.resets >= 1 and alone.resets == 0  # individual 0 stays diverged a few steps
    np.testing.assert_array_equal(batch.network.centres[1], alone.network.centres)
    np.testing.assert_array_equal(batch.network.widths[1], alone.network.widths)
    np.testing.assert_array_equal(batch.gains[1], alone.gains)


def test_a_masked_batch_steps_like_one_adapter_per_element():
    """Three robots as one batch (the tuner's), with per-element steps, masks and
    interrupts, against three adapters stepped alone: the same gains, plant gain, lead and
    noise estimates to rounding."""
    from gakf_tuner.adapter import batched_parameters
    from gakf_tuner.artifact import load_artifact
    from gakf_tuner.tuner_node import default_artifact
    p = load_artifact(default_artifact())[0]
    batch, singles = GainAdapter(batched_parameters(p, 3)), [GainAdapter(p) for _ in range(3)]
    rng = np.random.default_rng(4)
    poses, velocity = np.zeros((3, 3)), np.array([[0.4, 0.1, 0.0], [0.0, -0.3, 0.1],
                                                   [0.2, 0.2, 0.0]])
    for k in range(120):
        mask = rng.random(3) < 0.8
        restart = (rng.random(3) < 0.05) & mask
        dt = np.where(rng.random(3) < 0.2, 0.04, 0.02)
        poses = poses + dt[:, None] * velocity + rng.normal(0.0, 1e-3, (3, 3))
        command = velocity + rng.normal(0.0, 0.05, (3, 3))
        reference = poses + rng.normal(0.0, 0.01, (3, 3))
        acceleration = rng.normal(0.0, 0.1, (3, 3))
        saturated = rng.random(3) < 0.05
        batch.interrupt(restart)
        batch.step(poses, command, reference, dt, saturated, acceleration, velocity, mask=mask)
        for i in np.flatnonzero(mask):
            if restart[i]:
                singles[i].interrupt()
            singles[i].step(poses[i], command[i], reference[i], dt[i], saturated[i],
                            acceleration[i], velocity[i])
    for i, single in enumerate(singles):
        for name in ('applied_gains', 'plant_gain', 'lead', 'noise_variance',
                     'reference_noise'):
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(single, name),
                                       rtol=1e-12, atol=1e-15, err_msg=name)
        np.testing.assert_allclose(batch.network.weights[i], single.network.weights,
                                   rtol=1e-12, atol=1e-15)
    assert not np.allclose(batch.applied_gains[0], batch.applied_gains[1])  # it adapted


def test_batched_parameters_refuses_a_batch():
    from gakf_tuner.adapter import batched_parameters
    p = parameters()
    assert batched_parameters(p, 4).centres.shape == (4,) + np.shape(p.centres)
    with pytest.raises(AdapterError, match='needs the parameters of one adapter'):
        batched_parameters(batched_parameters(p, 2), 3)
