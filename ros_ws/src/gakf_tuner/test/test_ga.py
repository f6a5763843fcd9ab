import numpy as np
import pytest

from gakf_tuner.ga import (GAConfigError, GASettings, blend_crossover, diversity,
                           levy_probability, levy_step_mutation, reflect_into, run_ga,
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


def test_reflect_into_mirrors_at_the_bounds():
    low, high = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    np.testing.assert_allclose(reflect_into(np.array([1.25, -1.5]), low, high), [0.75, -0.5])
    np.testing.assert_allclose(reflect_into(np.array([2.25, 3.5]), low, high), [0.25, -0.5])
    np.testing.assert_allclose(reflect_into(np.array([-0.25, 0.5]), low, high), [0.25, 0.5])


def test_blend_crossover_draws_within_the_widened_parent_interval():
    parents = np.array([[0.0, 1.0, 2.0], [1.0, 1.0, 4.0]])
    low, high = np.full(3, -10.0), np.full(3, 10.0)
    children = blend_crossover(parents, 1.0, 0.5, low, high, np.random.default_rng(0))
    assert np.all(children[:, 0] >= -0.5) and np.all(children[:, 0] <= 1.5)
    np.testing.assert_array_equal(children[:, 1], [1.0, 1.0])   # equal parents: no spread
    assert np.all(children[:, 2] >= 1.0) and np.all(children[:, 2] <= 5.0)
    assert not np.array_equal(children, parents)
    untouched = blend_crossover(parents, 0.0, 0.5, low, high, np.random.default_rng(0))
    np.testing.assert_array_equal(untouched, parents)


def test_levy_step_mutation_moves_every_gene_of_a_mutated_child_within_bounds():
    children = np.zeros((200, 4))
    low, high = np.full(4, -1.0), np.full(4, 1.0)
    mutated = levy_step_mutation(children, 0.5, low, high, 0.01, 1.5, np.random.default_rng(2))
    moved = np.any(mutated != 0.0, axis=1)
    assert 70 < moved.sum() < 130
    assert np.all(mutated[moved] != 0.0)
    assert np.all(np.abs(mutated) <= 1.0)
    steps = np.abs(mutated[moved]).ravel() / 0.02
    # Mostly small steps of the range, and a heavy tail (Lévy, beta 1.5).
    assert np.median(steps) < 1.0 and np.max(steps) > 10.0


def test_diversity_of_a_collapsed_and_a_uniform_population():
    low, high = np.zeros(3), np.full(3, 2.0)
    assert diversity(np.ones((5, 3)), low, high) == 0.0
    assert diversity(np.array([[0.0, 0.0, 0.0], [2.0, 2.0, 2.0]]), low, high) == 0.5
    uniform = np.random.default_rng(0).uniform(low, high, (20000, 3))
    assert diversity(uniform, low, high) == pytest.approx(12 ** -0.5, rel=0.01)


def test_levy_operators_converge_and_record_diversity():
    settings = GASettings(generations=60, population=20, mutation_probability=0.6,
                          operators='levy')
    result = run_ga(sphere, LOW, HIGH, settings, np.random.default_rng(0))
    assert result.best_fitness < 0.005   # the paper's operators on this budget: 0.17
    assert len(result.history['diversity']) == 60
    assert result.history['diversity'][-1] < result.history['diversity'][0]


def test_operator_settings_are_checked():
    with pytest.raises(GAConfigError, match="operators must be one of paper, levy, got 'sbx'"):
        GASettings(operators='sbx')
    with pytest.raises(GAConfigError, match='levy_step_scale > 0'):
        GASettings(levy_step_scale=0.0)
