import numpy as np
import pytest

from gakf_tuner.ga import (GAConfigError, GASettings, levy_probability, run_ga,
                           single_point_crossover, single_point_mutation, tournament_select)

LOW, HIGH = np.full(6, -5.0), np.full(6, 5.0)


def sphere(genes):
    return np.sum((genes - 1.0) ** 2, axis=1)


def test_reproducible_for_a_seed():
    settings = GASettings(generations=15, population=12)
    a = run_ga(sphere, LOW, HIGH, settings, np.random.default_rng(3))
    b = run_ga(sphere, LOW, HIGH, settings, np.random.default_rng(3))
    assert {k: v for k, v in a.history.items() if k != 'elapsed_s'} == \
        {k: v for k, v in b.history.items() if k != 'elapsed_s'}
    np.testing.assert_array_equal(a.best_genes, b.best_genes)


def test_elitism_makes_the_best_fitness_non_increasing_and_it_converges():
    settings = GASettings(generations=60, population=20, mutation_probability=0.6)
    result = run_ga(sphere, LOW, HIGH, settings, np.random.default_rng(0))
    best = np.array(result.history['best'])
    assert np.all(np.diff(best) <= 0)
    assert best[-1] < 0.05 * best[0]
    assert result.evaluations == 20 + 60 * 19


def test_levy_probabilities_move_within_bounds_and_fixed_ones_do_not():
    settings = GASettings(generations=40, population=6)
    levy = run_ga(sphere, LOW, HIGH, settings, np.random.default_rng(1)).history
    assert len(set(levy['crossover_probability'])) > 10
    assert min(levy['crossover_probability']) >= 0.5 and max(levy['crossover_probability']) <= 1
    assert min(levy['mutation_probability']) >= 0.05 and max(levy['mutation_probability']) <= 0.9
    fixed = run_ga(sphere, LOW, HIGH, GASettings(generations=40, population=6,
                                                 fixed_probabilities=True),
                   np.random.default_rng(1)).history
    assert set(fixed['crossover_probability']) == {0.8}
    assert set(fixed['mutation_probability']) == {0.3}


def test_levy_probability_step():
    settings = GASettings(levy_scale=0.05)
    rng = np.random.default_rng(9)
    from gakf_tuner.levy import levy_steps
    expected = np.clip(0.8 + 0.05 * float(levy_steps(np.random.default_rng(9), 1.5)), 0.5, 1.0)
    assert levy_probability(0.8, (0.5, 1.0), settings, rng) == pytest.approx(expected)


def test_tournament_picks_the_fittest_contestant():
    fitness = np.array([5.0, 1.0, 3.0, 0.5])
    winners = tournament_select(fitness, 200, 4, np.random.default_rng(0))
    # With 4 contestants drawn with replacement the best (index 3) wins unless it is absent.
    assert np.mean(winners == 3) == pytest.approx(1 - 0.75 ** 4, abs=0.07)
    assert set(winners) <= {0, 1, 2, 3}


def test_single_point_crossover_swaps_tails():
    parents = np.array([[0.0] * 5, [1.0] * 5])
    children = single_point_crossover(parents, 1.0, np.random.default_rng(2))
    cut = int(np.argmax(children[0] == 1.0))
    assert 1 <= cut <= 4
    np.testing.assert_array_equal(children[0], [0.0] * cut + [1.0] * (5 - cut))
    np.testing.assert_array_equal(children[1], [1.0] * cut + [0.0] * (5 - cut))
    np.testing.assert_array_equal(single_point_crossover(parents, 0.0, np.random.default_rng(2)),
                                  parents)


def test_single_point_mutation_changes_one_gene_within_bounds():
    children = np.zeros((50, 6))
    mutated = single_point_mutation(children, 1.0, LOW, HIGH, 10.0, np.random.default_rng(4))
    assert np.all(np.sum(mutated != 0.0, axis=1) <= 1)
    assert np.all((mutated >= -5.0) & (mutated <= 5.0))
    assert np.any(np.abs(mutated) == 5.0)  # a large step is clipped to the bound


def test_settings_validation():
    with pytest.raises(GAConfigError, match='crossover: need 0 <= lo <= p <= hi <= 1'):
        GASettings(crossover_probability=0.2)
    with pytest.raises(GAConfigError, match='tournament must be in'):
        GASettings(population=4, tournament=5)
