"""Optimiser study (issue 13): the paper's GA against its variants and two reference optimisers
on the same fitness at the same budget.

``python -m gakf_tuner.optimizer_study [--out DIR] [--quick] [--fitness paper|default]``
(``scripts/results.sh --only optimizers optimizers_default``)

Variants (:data:`VARIANTS`), every one for every seed, ``generations + 1`` batches of
``population`` evaluations each (:mod:`gakf_tuner.optimizers`):

* ``ga_levy``: the paper's GA (single-point operators, Lévy-flight p_c and p_m, eq. 10);
* ``ga_fixed``: the same with p_c and p_m fixed (the paper's comparison);
* ``ga_levy_step``: blend crossover and Lévy-step mutation, Lévy-flight p_c and p_m;
* ``cmaes``: CMA-ES (the ``cmaes`` library);
* ``de``: SciPy's differential evolution.

Fitness ``paper`` (default): the paper's law on one noise-free mismatched circle over the full
60 s training horizon (``optimize --law paper --set single --duration 60``), deterministic.
``default``: what ``optimize`` runs without options (robust law, the noisy scenario set, 30 s,
fresh draws per batch); every best is then re-scored on one common draw.

Held out for every best chromosome: the daisy on the training plant, and the scenario set's
validation members (other mismatches, scored on a fixed draw). Writes ``optimizers.md``
(mean ± 95 % CI, the paired Lévy − fixed difference), ``optimizers.json`` and
``optimizers.png`` (best fitness against evaluations, mean and 95 % CI band over seeds).
"""

import argparse
from dataclasses import replace
import json
import math
import os
import sys
import time

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from gakf_tuner.controller_study import mean_ci  # noqa: E402
from gakf_tuner.ga import GASettings  # noqa: E402
from gakf_tuner.optimize import encoding_for, fitness_for, training_scenarios  # noqa: E402
from gakf_tuner.optimizers import run_method  # noqa: E402
from gakf_tuner.training import ScenarioSet, evaluate_population  # noqa: E402

#: name -> (method, GASettings overrides).
VARIANTS = {
    'ga_levy': ('ga', {}),
    'ga_fixed': ('ga', {'fixed_probabilities': True}),
    'ga_levy_step': ('ga', {'operators': 'levy'}),
    'cmaes': ('cmaes', {}),
    'de': ('de', {}),
}
#: The noise draw every best chromosome is re-scored on (no batch of a run uses it).
COMMON_DRAW = 1_000_000
#: fitness name -> (law, set, training horizon in s).
FITNESSES = {'paper': ('paper', 'single', 60.0), 'default': ('robust', 'noisy', 30.0)}


class Problem:
    """The fitness every variant minimises and the held-out scores of a chromosome."""

    def __init__(self, fitness_name, duration=None):
        law, which, horizon = FITNESSES[fitness_name]
        self.name, self.duration = fitness_name, duration or horizon
        self.encoding = encoding_for(law, 5)
        self.low, self.high = self.encoding.gene_bounds()
        # The study was run with the arithmetic mean over the set's members (before 2026-12-16).
        self.scenarios = training_scenarios('circle', self.duration, which, seed=1,
                                            aggregate='mean')
        self.fitness, self.noisy = fitness_for(self.encoding, self.scenarios)
        self.daisy = training_scenarios('daisy', self.duration, 'single', seed=1)
        self.validation = self._validation_set()

    def _validation_set(self):
        """The noisy set's validation members on the circle, as a set of their own."""
        base = training_scenarios('circle', self.duration, 'noisy', seed=1, aggregate='mean')
        return replace(base, members=base.validation, validation=())

    def training_score(self, genes):
        """Fitness of one chromosome on the common draw (the fitness itself if deterministic)."""
        if not self.noisy:
            return float(self.fitness(genes[None])[0])
        return self._score(genes, self.scenarios)

    def _score(self, genes, scenarios):
        draw = scenarios.draw(COMMON_DRAW) if isinstance(scenarios, ScenarioSet) else None
        return float(evaluate_population(genes[None], self.encoding, scenarios, draw)[0])

    def held_out(self, genes):
        """``{'daisy': ..., 'validation': ...}`` fitness of one chromosome."""
        return {'daisy': self._score(genes, self.daisy),
                'validation': self._score(genes, self.validation)}


def run_variant(problem, variant, seed, generations, population):
    """One optimisation; returns its record (scores, wall time, best-so-far curve)."""
    method, overrides = VARIANTS[variant]
    settings = GASettings(generations=generations, population=population, **overrides)
    started = time.perf_counter()
    result = run_method(method, problem.fitness, problem.low, problem.high, settings,
                        np.random.default_rng(seed), fresh_draws=problem.noisy)
    wall = time.perf_counter() - started
    curve = result.history['batch_best' if problem.noisy else 'best']
    return {'seed': seed, 'wall_s': wall, 'evaluations': result.evaluations,
            'best_fitness': problem.training_score(result.best_genes),
            **problem.held_out(result.best_genes), 'curve': curve,
            'curve_evaluations': result.history['evaluations'],
            'final_diversity': result.history['diversity'][-1]}


def run(quick, out_dir, fitness_name='paper', seeds=None, variants=tuple(VARIANTS)):
    """Every variant for every seed; write the result files; return the summary."""
    generations, population, duration = (3, 6, 5.0) if quick else (150, 40, None)
    seeds = list(range(2 if quick else 10)) if seeds is None else list(seeds)
    problem = Problem(fitness_name, duration)
    problem.training_score(problem.low + 0.5 * (problem.high - problem.low))  # compile first
    started = time.perf_counter()
    runs = {variant: [run_variant(problem, variant, seed, generations, population)
                      for seed in seeds] for variant in variants}
    summary = {'quick': quick, 'fitness': fitness_name, 'out': out_dir,
               'horizon_s': problem.duration,
               'seeds': seeds, 'generations': generations, 'population': population,
               'wall_s': time.perf_counter() - started, 'runs': runs, 'variants': {}}
    for variant, records in runs.items():
        summary['variants'][variant] = {
            key: dict(zip(('mean', 'ci95', 'n'), mean_ci([r[key] for r in records])))
            for key in ('best_fitness', 'daisy', 'validation', 'wall_s', 'final_diversity')}
        summary['variants'][variant]['median_best_fitness'] = float(
            np.median([r['best_fitness'] for r in records]))
    if 'ga_levy' in runs and 'ga_fixed' in runs:
        differences = [a['best_fitness'] - b['best_fitness']
                       for a, b in zip(runs['ga_levy'], runs['ga_fixed'])]
        summary['levy_minus_fixed'] = dict(zip(('mean', 'ci95', 'n'), mean_ci(differences)))
    write(summary, out_dir)
    return summary


def write(summary, out_dir):
    """optimizers.png, optimizers.json, optimizers.md."""
    os.makedirs(out_dir, exist_ok=True)
    plot(summary, os.path.join(out_dir, 'optimizers.png'))
    with open(os.path.join(out_dir, 'optimizers.json'), 'w', encoding='utf-8') as stream:
        json.dump(summary, stream, indent=2)
    with open(os.path.join(out_dir, 'optimizers.md'), 'w', encoding='utf-8') as stream:
        stream.write(table(summary))


def plot(summary, path):
    """Best fitness against evaluations per variant: mean and 95 % CI band over seeds."""
    figure, axes = plt.subplots(figsize=(7.5, 4.2))
    for variant, records in summary['runs'].items():
        curves = np.array([r['curve'] for r in records])
        evaluations = np.array(records[0]['curve_evaluations'])
        mean = curves.mean(axis=0)
        half = np.nan_to_num([mean_ci(curves[:, k])[1] for k in range(curves.shape[1])])
        line, = axes.plot(evaluations, mean, label=variant)
        axes.fill_between(evaluations, mean - half, mean + half, color=line.get_color(),
                          alpha=0.2)
    noisy = FITNESSES[summary['fitness']][1] == 'noisy'
    ylabel = ('best of each batch on its own noise draw (pose RMSE, m)' if noisy
              else 'best fitness so far (pose RMSE, m)')
    axes.set(xlabel='fitness evaluations', ylabel=ylabel, yscale='log',
             title=f"Optimisers on the {summary['fitness']} fitness "
                   f"({len(summary['seeds'])} seeds, 95 % CI)")
    axes.legend()
    axes.grid(alpha=0.3, which='both')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def table(summary):
    """The markdown report."""
    s = summary
    stage = 'optimizers' if s['fitness'] == 'paper' else f"optimizers_{s['fitness']}"
    command = f"scripts/results.sh{' --quick' if s['quick'] else ''} --only {stage}"
    lines = [f"# Optimiser study ({s['fitness']} fitness)", '',
             f"Command: `{command}` — {len(s['seeds'])} seeds, "
             f"{s['generations'] + 1} batches of {s['population']} evaluations per run, "
             f"training horizon {s['horizon_s']:g} s; wall {s['wall_s']:.0f} s on the 2-core "
             'machine. Mean ± 95 % CI over seeds (lower is better: pose RMSE in m); held out: '
             'the daisy on the training plant and the validation plants.', '',
             '| variant | best training fitness | median | daisy (held out) | validation '
             '(held out) | wall s | final diversity |', '|---|---|---|---|---|---|---|']
    for variant, v in s['variants'].items():
        cells = [f"{v[k]['mean']:.5f} ± {v[k]['ci95']:.2g}"
                 for k in ('best_fitness',)] + [f"{v['median_best_fitness']:.5f}"] + \
                [f"{v[k]['mean']:.5f} ± {v[k]['ci95']:.2g}" for k in ('daisy', 'validation')] + \
                [f"{v['wall_s']['mean']:.1f}", f"{v['final_diversity']['mean']:.3f}"]
        lines.append(f'| {variant} | ' + ' | '.join(cells) + ' |')
    if 'levy_minus_fixed' in s:
        d = s['levy_minus_fixed']
        contains_zero = math.isnan(d['ci95']) or abs(d['mean']) <= d['ci95']
        lines += ['', f"Paired difference ga_levy − ga_fixed (same seed): {d['mean']:+.2e} ± "
                      f"{d['ci95']:.2g} m: " + ('the interval contains 0, no measurable effect '
                                                'of the Lévy-flight probabilities.'
                                                if contains_zero else 'the interval excludes 0.')]
    lines += ['', '![optimisers](optimizers.png)', '']
    return '\n'.join(lines)


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='optimizer_study', description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=os.path.join('runs', 'studies'))
    parser.add_argument('--quick', action='store_true', help='2 seeds, 4 x 6, 5 s horizon')
    parser.add_argument('--fitness', choices=tuple(FITNESSES), default='paper')
    parser.add_argument('--seeds', type=int, default=None, help='number of seeds (default 10)')
    args = parser.parse_args(argv)
    summary = run(args.quick, args.out, args.fitness,
                  None if args.seeds is None else range(args.seeds))
    for variant, v in summary['variants'].items():
        print(f"{variant:13s} best {v['best_fitness']['mean']:.5f} (median "
              f"{v['median_best_fitness']:.5f}) daisy {v['daisy']['mean']:.5f} "
              f"wall {v['wall_s']['mean']:.1f} s")
    print(f"wrote {args.out}/optimizers.md in {summary['wall_s']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
