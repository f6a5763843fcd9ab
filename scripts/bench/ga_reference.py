#!/usr/bin/env python3
"""Benchmark: the paper's GA against CMA-ES and differential evolution at the paper's budget.

    scripts/bench/ga_reference.py --json FILE [--seeds 3] [--fitness paper|default]
                                  [--generations 150] [--population 40]

Every method minimises the same fitness (``paper``: the paper's law on the noise-free
mismatched circle over the 60 s training horizon, deterministic; ``default``: what
``optimize`` runs without options, best chromosomes re-scored on one common draw) with the
same budget, seeds 0 .. seeds-1 (gakf_tuner.optimizer_study). Writes
``{"methods": {"ga": {"best_fitness": [...], "wall_s": [...]}, "cmaes": ..., "de": ...,
"ga_levy_step": ...}}`` with the targets of issue 13: the default GA's median best fitness
within 5 % of the best method's median, and every wall time under 30 s on 2 cores.
"""

import argparse
import os
import platform
import sys

import numpy as np

from gakf_tuner.optimizer_study import FITNESSES, Problem, run_variant
from omni_robot.results import emit_json

#: Benchmark name -> optimizer_study variant (``ga``: what ``optimize`` runs by default).
METHODS = {'ga': 'ga_levy', 'cmaes': 'cmaes', 'de': 'de', 'ga_levy_step': 'ga_levy_step'}
WALL_TARGET_S = 30.0
WITHIN = 0.05


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--fitness', choices=tuple(FITNESSES), default='paper')
    parser.add_argument('--generations', type=int, default=150)
    parser.add_argument('--population', type=int, default=40)
    args = parser.parse_args()
    problem = Problem(args.fitness)
    problem.training_score(problem.low + 0.5 * (problem.high - problem.low))  # compile first
    methods = {}
    for name, variant in METHODS.items():
        records = [run_variant(problem, variant, seed, args.generations, args.population)
                   for seed in range(args.seeds)]
        methods[name] = {key: [r[key] for r in records]
                         for key in ('best_fitness', 'wall_s', 'evaluations', 'daisy',
                                     'validation')}
        print(f"{name}: best {np.round(methods[name]['best_fitness'], 6)} wall "
              f"{np.round(methods[name]['wall_s'], 1)} s", file=sys.stderr, flush=True)
    medians = {name: float(np.median(m['best_fitness'])) for name, m in methods.items()}
    best = min(medians.values())
    report = {
        'methods': methods, 'median_best_fitness': medians,
        'fitness': args.fitness, 'generations': args.generations,
        'population': args.population, 'seeds': list(range(args.seeds)),
        'targets': {
            'ga_median_within_5_percent_of_best': medians['ga'] <= (1.0 + WITHIN) * best,
            'ga_median_over_best_median': medians['ga'] / best,
            'every_wall_under_30_s': all(max(m['wall_s']) < WALL_TARGET_S
                                         for m in methods.values()),
            'max_wall_s': {name: max(m['wall_s']) for name, m in methods.items()},
        },
        'machine': {'cpus': os.cpu_count(),
                    'processor': platform.processor() or platform.machine(),
                    'python': platform.python_version()},
    }
    emit_json(report, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
