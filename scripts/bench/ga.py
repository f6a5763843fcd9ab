#!/usr/bin/env python3
"""Benchmark of the GA fitness: paper budget wall time, vectorised vs per-individual speed-up.

    scripts/bench/ga.py --json FILE [--generations 150] [--population 40] [--duration 60]
                        [--speedup-population 40] [--speedup-duration 10]

* ``paper_budget_wall_s``: a full ``run_ga`` of ``generations`` x ``population`` on the
  circle training scenario, 50 Hz over ``duration`` s (3000 closed-loop steps per
  evaluation at the defaults).
* ``vectorized_vs_loop_speedup``: the same ``speedup-population`` chromosomes scored once
  by :func:`evaluate_population` (the GA's fitness: the compiled kernel, gakf_tuner/fused.py)
  and once by :func:`evaluate_individually` (the node cores, one individual at a time), in
  this run; ``numpy_batched_vs_loop_speedup`` the same for the node cores batched
  (:func:`simulate`, the GA's fitness until the kernel).
* ``scenario_set_paper_budget_wall_s``: the same budget on the default noisy scenario set
  (:func:`noisy_set`: 5 members of 30 s, fresh noise draws every generation, elites
  re-scored), the scheduled law's encoding: what ``optimize`` runs for the shipped artifact
  (target 60 s on 2 cores).
* ``first_call_s``: the kernel's first call in this process (compiling it, or loading it from
  numba's cache on disk), outside the timings above.
* ``peak_rss_mib``: the process's peak resident memory.
"""

import argparse
from dataclasses import replace
import os
import platform
import resource
import sys
import time

import numpy as np

from gakf_tuner import fused
from gakf_tuner.ga import GASettings, run_ga
from gakf_tuner.optimize import encoding_for
from gakf_tuner.training import (Encoding, TrainingScenario, evaluate_individually,
                                 evaluate_population, noisy_set, simulate)
from omni_robot.results import emit_json


def numba_version():
    """numba's version, or None without it."""
    try:
        import numba
    except ImportError:
        return None
    return numba.__version__


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--generations', type=int, default=150)
    parser.add_argument('--population', type=int, default=40)
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--speedup-population', type=int, default=40)
    parser.add_argument('--speedup-duration', type=float, default=10.0)
    args = parser.parse_args()
    encoding = Encoding()
    low, high = encoding.gene_bounds()

    short = replace(TrainingScenario(), duration_s=args.speedup_duration)
    genes = encoding.random(np.random.default_rng(0), args.speedup_population)
    started = time.perf_counter()
    evaluate_population(genes[:1], encoding, replace(short, duration_s=0.1))
    first_call_s = time.perf_counter() - started
    started = time.perf_counter()
    vectorised = evaluate_population(genes, encoding, short)
    vectorised_s = time.perf_counter() - started
    started = time.perf_counter()
    batched = simulate(encoding.decode(genes), short)
    batched_s = time.perf_counter() - started
    started = time.perf_counter()
    looped = evaluate_individually(genes, encoding, short)
    loop_s = time.perf_counter() - started
    max_difference = float(np.max(np.abs(vectorised - looped)))
    batched_difference = float(np.max(np.abs(batched - looped)))

    scenario = replace(TrainingScenario(), duration_s=args.duration)
    settings = GASettings(generations=args.generations, population=args.population)
    started = time.perf_counter()
    result = run_ga(lambda g: evaluate_population(g, encoding, scenario), low, high, settings,
                    np.random.default_rng(1))
    paper_s = time.perf_counter() - started
    scheduled, scenarios = encoding_for('scheduled', 5), noisy_set()
    started = time.perf_counter()
    set_result = run_ga(lambda g, generation: evaluate_population(
        g, scheduled, scenarios, scenarios.draw(generation)), *scheduled.gene_bounds(), settings,
        np.random.default_rng(1), fresh_draws=True)
    set_s = time.perf_counter() - started
    steps = int(round(args.duration / scenario.dt))
    report = {
        'paper_budget_wall_s': paper_s,
        'paper_budget': {'generations': args.generations, 'population': args.population,
                         'steps_per_evaluation': steps, 'evaluations': result.evaluations,
                         'best_fitness_rmse_m': result.best_fitness},
        'closed_loop_steps_per_s': result.evaluations * steps / paper_s,
        'scenario_set_paper_budget_wall_s': set_s,
        'scenario_set': {'members': len(scenarios.members),
                         'steps_per_member': scenarios.members[0].steps(),
                         'evaluations': set_result.evaluations,
                         'best_fitness_rmse_m': set_result.best_fitness},
        'vectorized_vs_loop_speedup': loop_s / vectorised_s,
        'numpy_batched_vs_loop_speedup': loop_s / batched_s,
        'compiled_kernel': fused.supports(scenario, scenario.robot_config((1, 1, 1), (0, 0, 0),
                                                                          (0, 0, 0))),
        'first_call_s': first_call_s,
        'speedup_budget': {'population': args.speedup_population,
                           'duration_s': args.speedup_duration, 'vectorized_s': vectorised_s,
                           'numpy_batched_s': batched_s, 'loop_s': loop_s,
                           'max_fitness_difference': max_difference,
                           'numpy_batched_max_fitness_difference': batched_difference},
        'peak_rss_mib': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        'targets': {'paper_budget_wall_s': 20.0, 'vectorized_vs_loop_speedup': 30.0,
                    'scenario_set_paper_budget_wall_s': 60.0},
        'machine': {'cpus': os.cpu_count(), 'processor': platform.processor() or platform.machine(),
                    'python': platform.python_version(), 'numpy': np.__version__,
                    'numba': numba_version()},
    }
    emit_json(report, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
