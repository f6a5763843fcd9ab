"""One budget, three optimisers of the same fitness: the paper's GA, CMA-ES and differential
evolution (issue 13).

Pure core (numpy; ``cmaes`` and SciPy for the reference methods, maintained libraries, not
re-implementations). Every method minimises the same batched fitness
``evaluate(genes (P, G)) -> (P,)`` within the same gene bounds, and gets the same budget:
``generations + 1`` batches of ``population`` evaluations (the initial population and
``generations`` more; the GA does not re-score its elite on a deterministic fitness, so it
spends ``generations * elites`` fewer).

* ``ga``: :func:`gakf_tuner.ga.run_ga` (its operators and probabilities in GASettings).
* ``cmaes``: ``cmaes.CMA`` on the genes scaled to ``[0, 1]``, started at the centre of the
  box with ``sigma0 = 0.25`` (a quarter of every range, the usual advice), its population
  ``population`` (at least 4), infeasible samples resampled then clipped by the library.
* ``de``: ``scipy.optimize.differential_evolution`` (its default ``best1bin``, dithered
  mutation 0.5–1, recombination 0.7), vectorised with deferred updating, no polishing, no
  early stop, its initial population drawn uniformly like the GA's (at least 5).

:class:`BudgetedFitness` wraps the fitness the same way for all three: it numbers the batches
(the generation a noisy fitness draws its noise for), and records after every batch the best
fitness so far, the batch's best, mean and diversity, the evaluations and the time (on a noisy
fitness the best so far is the luckiest draw: read the batch's best).
"""

from dataclasses import dataclass, field
import time

import numpy as np

from gakf_tuner.ga import GAConfigError, GASettings, diversity, run_ga

#: The methods of :func:`run_method`.
METHODS = ('ga', 'cmaes', 'de')
#: CMA-ES's initial step as a fraction of every gene's range.
CMAES_SIGMA0 = 0.25
#: Smallest population each method can use.
MINIMUM_POPULATION = {'ga': 2, 'cmaes': 4, 'de': 5}
#: The score CMA-ES is told for a non-finite fitness (a diverged run): worse than any RMSE.
NON_FINITE_SCORE = 1.0e6


@dataclass
class OptimizerResult:
    """Best chromosome, its fitness as the method scored it, the per-batch history."""

    method: str
    best_genes: np.ndarray
    best_fitness: float
    evaluations: int
    history: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)


class BudgetedFitness:
    """A batched fitness that numbers its batches and records the search.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(genes)``, or with ``fresh_draws`` ``evaluate(genes, batch)``.
    low, high : numpy.ndarray
        Gene bounds (for the diversity).
    fresh_draws : bool
        The fitness is noisy and draws its noise per batch.
    progress : callable, optional
        Called after every batch as ``progress(batch, best, mean, diversity, elapsed_s)``.
    """

    def __init__(self, evaluate, low, high, fresh_draws=False, progress=None):
        self._evaluate, self._low, self._high = evaluate, low, high
        self._fresh_draws, self._progress = fresh_draws, progress
        self._started = time.perf_counter()
        self.batches = 0
        self.evaluations = 0
        self.best_fitness = np.inf
        self.best_genes = None
        self.history = {'best': [], 'batch_best': [], 'mean': [], 'diversity': [],
                        'evaluations': [], 'elapsed_s': []}

    def __call__(self, genes, generation=None):
        """Fitness of ``genes`` (P, G); ``generation`` (the GA's) is checked, not trusted."""
        genes = np.asarray(genes, dtype=float)
        if generation is not None and generation != self.batches:
            raise RuntimeError(f'batch {self.batches} asked for generation {generation}')
        fitness = np.asarray(self._evaluate(genes, self.batches) if self._fresh_draws
                             else self._evaluate(genes), dtype=float)
        finite = np.where(np.isfinite(fitness), fitness, np.inf)
        best = int(np.argmin(finite))
        if finite[best] < self.best_fitness:
            self.best_fitness, self.best_genes = float(finite[best]), genes[best].copy()
        self.evaluations += len(genes)
        elapsed = time.perf_counter() - self._started
        record = {'best': self.best_fitness, 'batch_best': float(finite[best]),
                  'mean': float(np.mean(finite)),
                  'diversity': diversity(genes, self._low, self._high),
                  'evaluations': self.evaluations, 'elapsed_s': elapsed}
        for key, value in record.items():
            self.history[key].append(value)
        if self._progress is not None:
            self._progress(self.batches, record['best'], record['mean'], record['diversity'],
                           elapsed)
        self.batches += 1
        return fitness


def check_budget(method, generations, population):
    """Refuse a method this repository does not know or a budget it cannot use."""
    if method not in METHODS:
        raise GAConfigError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    if generations < 0:
        raise GAConfigError(f'--generations must be >= 0, got {generations}')
    if population < MINIMUM_POPULATION[method]:
        raise GAConfigError(f'--population must be >= {MINIMUM_POPULATION[method]} for '
                            f'--method {method}, got {population}')


def run_cmaes(fitness, low, high, generations, population, rng):
    """CMA-ES (``cmaes.CMA``) over ``generations + 1`` batches; returns its settings."""
    from cmaes import CMA
    span = high - low
    seed = int(rng.integers(0, 2**31 - 1))
    optimizer = CMA(mean=np.full(len(low), 0.5), sigma=CMAES_SIGMA0,
                    bounds=np.tile([0.0, 1.0], (len(low), 1)), seed=seed,
                    population_size=population)
    for _ in range(generations + 1):
        unit = np.array([optimizer.ask() for _ in range(population)])
        scores = fitness(low + unit * span)
        scores = np.where(np.isfinite(scores), scores, NON_FINITE_SCORE)
        optimizer.tell(list(zip(unit, scores)))
    return {'library': 'cmaes', 'sigma0_fraction_of_range': CMAES_SIGMA0,
            'initial_mean': 'centre of the bounds', 'population_size': population,
            'seed': seed}


def run_de(fitness, low, high, generations, population, rng):
    """SciPy's differential evolution over ``generations + 1`` batches; returns its settings."""
    from scipy.optimize import differential_evolution
    initial = rng.uniform(low, high, (population, len(low)))
    settings = {'library': 'scipy.optimize.differential_evolution', 'strategy': 'best1bin',
                'mutation': (0.5, 1.0), 'recombination': 0.7, 'updating': 'deferred',
                'polish': False, 'tol': 0.0, 'population_size': population,
                'initial_population': 'uniform within the bounds'}
    differential_evolution(
        lambda genes: fitness(genes.T), list(zip(low, high)), strategy=settings['strategy'],
        maxiter=generations, init=initial, mutation=settings['mutation'],
        recombination=settings['recombination'], updating='deferred', vectorized=True,
        polish=False, tol=0.0, atol=0.0, rng=rng)
    return settings


def run_method(method, evaluate, low, high, ga_settings, rng, fresh_draws=False,
               progress=None):
    """Minimise ``evaluate`` with ``method`` at the budget of ``ga_settings``.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    evaluate : callable
        Batched fitness (``evaluate(genes, batch)`` with ``fresh_draws``).
    low, high : numpy.ndarray
        Gene bounds.
    ga_settings : GASettings
        The budget (``generations``, ``population``) for every method; the GA's own settings.
    rng : numpy.random.Generator
        The only source of randomness (CMA-ES gets its seed from it).
    fresh_draws : bool
        A noisy fitness (new draws each batch; the GA re-scores its elites).
    progress : callable, optional
        See :class:`BudgetedFitness`.

    Returns
    -------
    OptimizerResult
        The GA's best is the best of its final population; CMA-ES's and DE's the best
        chromosome they evaluated (the same on a deterministic fitness).
    """
    if not isinstance(ga_settings, GASettings):
        raise TypeError('ga_settings must be a GASettings')
    check_budget(method, ga_settings.generations, ga_settings.population)
    fitness = BudgetedFitness(evaluate, low, high, fresh_draws, progress)
    if method == 'ga':
        result = run_ga(fitness, low, high, ga_settings, rng, fresh_draws=fresh_draws)
        history = dict(fitness.history,
                       crossover_probability=result.history['crossover_probability'],
                       mutation_probability=result.history['mutation_probability'])
        return OptimizerResult(method, result.best_genes, result.best_fitness,
                               fitness.evaluations, history, ga_settings.as_dict())
    runner = run_cmaes if method == 'cmaes' else run_de
    settings = runner(fitness, low, high, ga_settings.generations, ga_settings.population, rng)
    return OptimizerResult(method, fitness.best_genes, fitness.best_fitness,
                           fitness.evaluations, fitness.history, settings)
