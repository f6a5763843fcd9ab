"""Genetic algorithm with Lévy-flight crossover and mutation probabilities (paper §2.4.1, eq. 10).

Pure core (numpy only). Real-coded chromosomes with per-gene bounds;
tournament selection and elitism. Two operator sets:

* ``paper`` (the paper's): single-point crossover, single-point mutation (one gene
  per mutated child moves by a Gaussian step of ``mutation_scale`` times its
  range, clipped).
* ``levy``: blend crossover (BLX-alpha, each gene of a child drawn uniformly from its
  parents' interval widened by ``blend_alpha`` of its length each side) and Lévy-step
  mutation (every gene of a mutated child moves by ``levy_step_scale`` times its range
  times a Lévy step of eq. 10, reflected into its bounds): the paper's Lévy flight
  applied to the step itself, mostly small moves and, with a heavy tail, long jumps that
  keep the population from collapsing.

Each generation the crossover and mutation probabilities take a Lévy-flight step
(eq. 10) scaled by ``levy_scale`` and clipped to their bounds — or stay fixed (the
comparison baseline). The history records the population's diversity (see
:func:`diversity`). Reproducible for a seed: every random draw comes from one Generator.
"""

from dataclasses import dataclass, field
import time

import numpy as np

from gakf_tuner.artifact import plain_dict

from gakf_tuner.levy import levy_steps


#: The operator sets of :class:`GASettings`.
OPERATORS = ('paper', 'levy')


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
        Standard deviation of a mutation as a fraction of the gene's range (``paper``).
    operators : str
        ``'paper'`` (single-point crossover and mutation) or ``'levy'`` (blend crossover,
        Lévy-step mutation).
    blend_alpha : float
        Widening of the BLX-alpha interval (``levy``).
    levy_step_scale : float
        Lévy-step mutation size as a fraction of the gene's range (``levy``).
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
    operators: str = 'paper'
    blend_alpha: float = 0.5
    levy_step_scale: float = 0.01

    def __post_init__(self):
        if self.operators not in OPERATORS:
            raise GAConfigError(f"operators must be one of {', '.join(OPERATORS)}, got "
                                f"{self.operators!r}")
        if not (self.blend_alpha >= 0.0 and self.levy_step_scale > 0.0):
            raise GAConfigError('blend_alpha must be >= 0 and levy_step_scale > 0, got '
                                f'{self.blend_alpha}, {self.levy_step_scale}')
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


def blend_crossover(parents, probability, alpha, low, high, rng):
    """BLX-alpha: pairs (0, 1), (2, 3), ... with ``probability`` are replaced by two children
    whose every gene is drawn from ``U(min - alpha d, max + alpha d)`` of the parents' genes
    (``d = |a - b|``), clipped to the bounds."""
    children = parents.copy()
    for i in range(0, len(parents) - 1, 2):
        if rng.random() < probability:
            a, b = parents[i], parents[i + 1]
            spread = alpha * np.abs(a - b)
            lo, hi = np.minimum(a, b) - spread, np.maximum(a, b) + spread
            children[i:i + 2] = np.clip(rng.uniform(lo, hi, (2, len(a))), low, high)
    return children


def reflect_into(values, low, high):
    """``values`` folded back into ``[low, high]`` at the bounds (a mirror, any distance)."""
    span = high - low
    folded = np.mod(values - low, 2.0 * span)
    return low + np.where(folded > span, 2.0 * span - folded, folded)


def levy_step_mutation(children, probability, low, high, scale, beta, rng):
    """Each child, with ``probability``, moves every gene by ``scale * range * Levy(beta)``
    (eq. 10's step), reflected into its bounds."""
    mutated = children.copy()
    chosen = rng.random(len(children)) < probability
    steps = levy_steps(rng, beta, (int(chosen.sum()), children.shape[1]))
    mutated[chosen] = reflect_into(mutated[chosen] + scale * (high - low) * steps, low, high)
    return mutated


def diversity(population, low, high):
    """Mean over genes of the population's standard deviation, each gene scaled to its range
    (0: collapsed to one point; 0.29: uniform over the bounds)."""
    return float(np.mean(np.std((population - low) / (high - low), axis=0)))


def breed(parents, p_c, p_m, low, high, settings, rng):
    """Children of ``parents`` by the operator set of ``settings``."""
    if settings.operators == 'levy':
        children = blend_crossover(parents, p_c, settings.blend_alpha, low, high, rng)
        return levy_step_mutation(children, p_m, low, high, settings.levy_step_scale,
                                  settings.beta, rng)
    children = single_point_crossover(parents, p_c, rng)
    return single_point_mutation(children, p_m, low, high, settings.mutation_scale, rng)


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
        Called as ``progress(generation, best, mean, p_c, p_m, elapsed_s, diversity)``.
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
               'elapsed_s': [], 'diversity': []}
    for generation in range(1, settings.generations + 1):
        if not settings.fixed_probabilities:
            p_c = levy_probability(p_c, settings.crossover_bounds, settings, rng)
            p_m = levy_probability(p_m, settings.mutation_bounds, settings, rng)
        order = np.argsort(fitness, kind='stable')
        elites = population[order[:settings.elites]]
        elite_fitness = fitness[order[:settings.elites]]
        parents = population[tournament_select(
            fitness, settings.population - settings.elites, settings.tournament, rng)]
        children = breed(parents, p_c, p_m, low, high, settings, rng)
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
                           ('elapsed_s', elapsed), ('diversity', diversity(population, low, high))):
            history[key].append(value)
        if progress is not None:
            progress(generation, history['best'][-1], history['mean'][-1], p_c, p_m, elapsed,
                     history['diversity'][-1])
    best = int(np.argmin(np.where(np.isfinite(fitness), fitness, np.inf)))
    return GAResult(population[best].copy(), float(fitness[best]), history, evaluations)
