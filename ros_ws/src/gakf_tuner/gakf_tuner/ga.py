"""Genetic algorithm with Lévy-flight crossover and mutation probabilities (paper §2.4.1, eq. 10).

Pure core (numpy only). Real-coded chromosomes with per-gene bounds;
tournament selection, single-point crossover, single-point mutation (one gene
per mutated child moves by a Gaussian step of ``mutation_scale`` times its
range, clipped), elitism. Each generation the crossover and mutation
probabilities take a Lévy-flight step (eq. 10) scaled by ``levy_scale`` and
clipped to their bounds — or stay fixed (the comparison baseline).
Reproducible for a seed: every random draw comes from one Generator.
"""

from dataclasses import dataclass, field
import time

import numpy as np

from gakf_tuner.artifact import plain_dict

from gakf_tuner.levy import levy_steps


class GAConfigError(ValueError):
    """Raised for invalid GA settings."""


@dataclass(frozen=True)
class GASettings:
    """Settings of the GA.

    Parameters
    ----------
    generations : int
        Number of generations (paper: 150).
    population : int
        Individuals per generation.
    tournament : int
        Tournament size of the selection.
    elites : int
        Best individuals copied unchanged into the next generation.
    crossover_probability, mutation_probability : float
        Initial ``p_c`` and ``p_m``.
    crossover_bounds, mutation_bounds : tuple
        Bounds the Lévy flight keeps ``p_c`` and ``p_m`` in.
    fixed_probabilities : bool
        True: ``p_c`` and ``p_m`` never change (the baseline).
    beta : float
        Lévy stability index of eq. 10.
    levy_scale : float
        Step size multiplying the Lévy step.
    mutation_scale : float
        Standard deviation of a mutation as a fraction of the gene's range.
    """

    generations: int = 150
    population: int = 40
    tournament: int = 3
    elites: int = 1
    crossover_probability: float = 0.8
    mutation_probability: float = 0.3
    crossover_bounds: tuple = (0.5, 1.0)
    mutation_bounds: tuple = (0.05, 0.9)
    fixed_probabilities: bool = False
    beta: float = 1.5
    levy_scale: float = 0.05
    mutation_scale: float = 0.1

    def __post_init__(self):
        if self.generations < 0 or self.population < 2:
            raise GAConfigError('generations must be >= 0 and population >= 2')
        if not 1 <= self.tournament <= self.population:
            raise GAConfigError(f'tournament must be in [1, population], got {self.tournament}')
        if not 0 <= self.elites < self.population:
            raise GAConfigError(f'elites must be in [0, population), got {self.elites}')
        for name in ('crossover', 'mutation'):
            lo, hi = getattr(self, f'{name}_bounds')
            p = getattr(self, f'{name}_probability')
            if not 0.0 <= lo <= p <= hi <= 1.0:
                raise GAConfigError(f'{name}: need 0 <= lo <= p <= hi <= 1, got '
                                    f'{lo}, {p}, {hi}')

    def as_dict(self):
        """Plain-data form for the artifact's provenance."""
        return plain_dict(self)


@dataclass
class GAResult:
    """Outcome of a run: the best chromosome and the per-generation history."""

    best_genes: np.ndarray
    best_fitness: float
    history: dict = field(default_factory=dict)
    evaluations: int = 0


def tournament_select(fitness, count, size, rng):
    """Indices of ``count`` winners of tournaments of ``size`` (lowest fitness wins)."""
    contestants = rng.integers(0, len(fitness), (count, size))
    return contestants[np.arange(count), np.argmin(fitness[contestants], axis=1)]


def single_point_crossover(parents, probability, rng):
    """Pairs (0, 1), (2, 3), ... swap their tails after one random cut with ``probability``."""
    children = parents.copy()
    genes = parents.shape[1]
    for i in range(0, len(parents) - 1, 2):
        if rng.random() < probability:
            cut = rng.integers(1, genes)
            children[i, cut:], children[i + 1, cut:] = parents[i + 1, cut:], parents[i, cut:]
    return children


def single_point_mutation(children, probability, low, high, scale, rng):
    """Each child, with ``probability``, moves one random gene by ``N(0, (scale*range)^2)``."""
    mutated = children.copy()
    for i in range(len(children)):
        if rng.random() < probability:
            gene = rng.integers(0, children.shape[1])
            step = rng.normal(0.0, scale * (high[gene] - low[gene]))
            mutated[i, gene] = np.clip(mutated[i, gene] + step, low[gene], high[gene])
    return mutated


def levy_probability(current, bounds, settings, rng):
    """Eq. 10: ``p <- clip(p + levy_scale * Levy(beta), lo, hi)``."""
    step = float(levy_steps(rng, settings.beta))
    return float(np.clip(current + settings.levy_scale * step, bounds[0], bounds[1]))


def run_ga(evaluate, low, high, settings, rng, initial=None, progress=None, fresh_draws=False):
    """Minimise ``evaluate(genes (P, G)) -> fitness (P,)`` within ``[low, high]``.

    Parameters
    ----------
    evaluate : callable
        Batched fitness; with ``fresh_draws`` called as ``evaluate(genes, generation)``.
    low, high : numpy.ndarray, shape (G,)
        Gene bounds.
    settings : GASettings
    rng : numpy.random.Generator
    initial : numpy.ndarray, optional
        Initial population (default: uniform within the bounds).
    progress : callable, optional
        Called as ``progress(generation, best, mean, p_c, p_m, elapsed_s)``.
    fresh_draws : bool
        A noisy fitness: each generation is scored on its own noise draws (the same for every
        individual of it), and the elites are scored again with the children on the new
        draws instead of keeping a lucky old score.

    Returns
    -------
    GAResult
    """
    started = time.perf_counter()
    population = (rng.uniform(low, high, (settings.population, len(low)))
                  if initial is None else np.array(initial, dtype=float))
    def score(genes, generation):
        return np.asarray(evaluate(genes, generation) if fresh_draws else evaluate(genes),
                          dtype=float)
    fitness = score(population, 0)
    evaluations = len(population)
    p_c, p_m = settings.crossover_probability, settings.mutation_probability
    history = {'best': [], 'mean': [], 'crossover_probability': [], 'mutation_probability': [],
               'elapsed_s': []}
    for generation in range(1, settings.generations + 1):
        if not settings.fixed_probabilities:
            p_c = levy_probability(p_c, settings.crossover_bounds, settings, rng)
            p_m = levy_probability(p_m, settings.mutation_bounds, settings, rng)
        order = np.argsort(fitness, kind='stable')
        elites = population[order[:settings.elites]]
        elite_fitness = fitness[order[:settings.elites]]
        parents = population[tournament_select(
            fitness, settings.population - settings.elites, settings.tournament, rng)]
        children = single_point_crossover(parents, p_c, rng)
        children = single_point_mutation(children, p_m, low, high, settings.mutation_scale, rng)
        population = np.vstack([elites, children])
        if fresh_draws:
            fitness = score(population, generation)
            evaluations += len(population)
        else:
            fitness = np.concatenate([elite_fitness, score(children, generation)])
            evaluations += len(children)
        finite = np.where(np.isfinite(fitness), fitness, np.inf)
        elapsed = time.perf_counter() - started
        for key, value in (('best', float(np.min(finite))), ('mean', float(np.mean(finite))),
                           ('crossover_probability', p_c), ('mutation_probability', p_m),
                           ('elapsed_s', elapsed)):
            history[key].append(value)
        if progress is not None:
            progress(generation, history['best'][-1], history['mean'][-1], p_c, p_m, elapsed)
    best = int(np.argmin(np.where(np.isfinite(fitness), fitness, np.inf)))
    return GAResult(population[best].copy(), float(fitness[best]), history, evaluations)
