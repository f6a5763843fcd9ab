import numpy as np
import pytest
import yaml

from gakf_tuner import optimize
from gakf_tuner.ga import GAConfigError, GASettings
from gakf_tuner.optimizers import BudgetedFitness, check_budget, run_method

LOW, HIGH = np.full(6, -5.0), np.full(6, 5.0)


def sphere(genes):
    return np.sum((genes - 1.0) ** 2, axis=1)


@pytest.mark.parametrize('method, evaluations', [('ga', 12 + 30 * 11), ('cmaes', 31 * 12),
                                                 ('de', 31 * 12)])
def test_every_method_spends_the_same_budget_and_converges(method, evaluations):
    settings = GASettings(generations=30, population=12, mutation_probability=0.6)
    result = run_method(method, sphere, LOW, HIGH, settings, np.random.default_rng(4))
    assert result.evaluations == evaluations   # the GA does not re-score its elite
    assert len(result.history['best']) == 31
    assert np.all(np.diff(result.history['best']) <= 0.0)
    assert result.best_fitness == pytest.approx(sphere(result.best_genes[None])[0])
    assert result.best_fitness < 0.1 * result.history['batch_best'][0]
    assert np.all(result.best_genes >= LOW) and np.all(result.best_genes <= HIGH)


@pytest.mark.parametrize('method', ['cmaes', 'de'])
def test_reference_methods_are_reproducible_for_a_seed(method):
    settings = GASettings(generations=5, population=8)
    a = run_method(method, sphere, LOW, HIGH, settings, np.random.default_rng(9))
    b = run_method(method, sphere, LOW, HIGH, settings, np.random.default_rng(9))
    np.testing.assert_array_equal(a.best_genes, b.best_genes)
    assert a.history['mean'] == b.history['mean']
    c = run_method(method, sphere, LOW, HIGH, settings, np.random.default_rng(10))
    assert not np.array_equal(a.best_genes, c.best_genes)


def test_a_noisy_fitness_gets_the_batch_number_and_the_ga_its_generation():
    seen = []

    def noisy(genes, batch):
        seen.append((batch, len(genes)))
        return sphere(genes) + batch

    settings = GASettings(generations=3, population=6)
    result = run_method('ga', noisy, LOW, HIGH, settings, np.random.default_rng(0),
                        fresh_draws=True)
    assert seen == [(0, 6), (1, 6), (2, 6), (3, 6)]    # elites re-scored on the new draw
    assert result.history['batch_best'][-1] == pytest.approx(result.best_fitness)
    seen.clear()
    run_method('de', noisy, LOW, HIGH, settings, np.random.default_rng(0), fresh_draws=True)
    assert seen == [(0, 6), (1, 6), (2, 6), (3, 6)]


def test_budgeted_fitness_records_each_batch_and_refuses_a_wrong_generation():
    fitness = BudgetedFitness(sphere, LOW, HIGH)
    fitness(np.array([[1.0] * 6, [2.0] * 6]))
    fitness(np.array([[3.0] * 6]))
    assert fitness.history['best'] == [0.0, 0.0]
    assert fitness.history['batch_best'] == [0.0, 24.0]
    assert fitness.history['mean'] == [3.0, 24.0]
    assert fitness.history['evaluations'] == [2, 3]
    assert fitness.history['diversity'] == [pytest.approx(0.05), 0.0]
    with pytest.raises(RuntimeError, match='batch 2 asked for generation 5'):
        fitness(np.zeros((1, 6)), 5)


def test_unusable_budgets_are_refused_naming_the_flag():
    with pytest.raises(GAConfigError, match="--method must be one of ga, cmaes, de, got 'pso'"):
        check_budget('pso', 10, 10)
    with pytest.raises(GAConfigError, match='--population must be >= 4 for --method cmaes, '
                                            'got 3'):
        check_budget('cmaes', 10, 3)
    with pytest.raises(GAConfigError, match='--population must be >= 5 for --method de, got 4'):
        check_budget('de', 10, 4)
    with pytest.raises(GAConfigError, match='--generations must be >= 0, got -1'):
        check_budget('ga', -1, 10)


def test_optimize_refuses_a_bad_method_or_budget(tmp_path, capsys):
    out = str(tmp_path / 'a.yaml')
    assert optimize.main(['--method', 'pso', '--out', out]) == 2
    assert "optimize: --method must be one of ga, cmaes, de, got 'pso'" in capsys.readouterr().err
    assert optimize.main(['--method', 'cmaes', '--population', '3', '--out', out]) == 2
    assert ('optimize: --population must be >= 4 for --method cmaes, got 3'
            in capsys.readouterr().err)
    assert not (tmp_path / 'a.yaml').exists()


def test_optimize_with_a_reference_method_writes_its_provenance(tmp_path):
    out = tmp_path / 'de.yaml'
    assert optimize.main(['--method', 'de', '--generations', '1', '--population', '5',
                          '--duration', '1', '--set', 'single', '--law', 'paper', '--quiet',
                          '--out', str(out)]) == 0
    provenance = yaml.safe_load(out.read_text())['provenance']
    assert provenance['method'] == 'de' and provenance['evaluations'] == 10
    assert provenance['optimizer']['strategy'] == 'best1bin'
    assert provenance['optimizer']['population_size'] == 5
    assert len(provenance['fitness_history']['diversity']) == 2
    assert provenance['best_fitness_rmse_m'] == min(provenance['fitness_history']['batch_best'])
