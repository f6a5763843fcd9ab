from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner.training import (Encoding, ScenarioSet, TrainingScenario,
                                 evaluate_individually, evaluate_population, noisy_set,
                                 simulate, take)

SHORT = replace(TrainingScenario(), duration_s=4.0)


def test_encoding_round_trip_and_bounds():
    encoding = Encoding(hidden=4)
    assert encoding.size == 3 * 4 * 3 + 3 * 4 + 3 * 4 + 9 + 3
    genes = encoding.random(np.random.default_rng(0), 7)
    low, high = encoding.gene_bounds()
    assert np.all((genes >= low) & (genes <= high))
    params = encoding.decode(genes)
    assert params.centres.shape == (7, 3, 4, 3) and params.kp.shape == (7, 3)
    np.testing.assert_array_equal(take(params, 2).weights, params.weights[2])
    np.testing.assert_allclose(params.eta_gains, 10.0 ** genes[:, -3:])


def test_batched_cores_score_as_per_individual():
    # The GA's evaluate_population runs the compiled kernel (test_fused.py); this is the
    # numpy path it falls back to.
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(11), 6)
    batched = simulate(encoding.decode(genes), SHORT)
    single = evaluate_individually(genes, encoding, SHORT)
    np.testing.assert_allclose(batched, single, rtol=1e-10, atol=0)
    assert len(set(np.round(batched, 6))) == 6  # six different individuals, six fitnesses


def test_single_individual_batch_equals_loop_with_noise():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(12), 1)
    noisy = replace(SHORT, sensor_sigma_xy=0.01, wheel_speed_noise_std=0.2, seed=4)
    # With one individual the batch and the loop draw the same noise stream.
    np.testing.assert_allclose(evaluate_population(genes, encoding, noisy),
                               evaluate_individually(genes, encoding, noisy), rtol=1e-12)


def test_fitness_is_reproducible():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(13), 3)
    np.testing.assert_array_equal(evaluate_population(genes, encoding, SHORT),
                                  evaluate_population(genes, encoding, SHORT))


def test_record_gives_errors_and_gains_within_bounds():
    encoding = Encoding()
    params = take(encoding.decode(encoding.random(np.random.default_rng(14), 1)), 0)
    rmse, errors, gains, resets = simulate(params, SHORT, record=True)
    assert errors.shape == (200,) and gains.shape == (200, 3, 3)
    assert rmse == pytest.approx(np.sqrt(np.mean(errors ** 2)))
    assert np.all(gains[:, 0] >= 0.5) and np.all(gains[:, 0] <= 20.0)
    assert resets == 0


def test_members_combine_by_their_geometric_or_arithmetic_mean():
    """0.1 mm and 10 mm: the geometric mean 1 mm counts a halving of either alike; the
    arithmetic mean 5.05 mm hardly sees the first."""
    member = TrainingScenario()
    rmse = np.array([[1e-4, 1e-2], [5e-5, 1e-2]])
    geometric = ScenarioSet((member, member), aggregate='geometric')
    np.testing.assert_allclose(geometric.combine(rmse), [1e-3, np.sqrt(5e-7)], rtol=1e-12)
    arithmetic = ScenarioSet((member, member))
    np.testing.assert_allclose(arithmetic.combine(rmse), [5.05e-3, 5.025e-3], rtol=1e-12)
    assert noisy_set().aggregate == 'geometric'
    with pytest.raises(ValueError, match="aggregate must be one of"):
        ScenarioSet((member,), aggregate='median')
