"""GA study (issue 6): Lévy-flight vs fixed crossover/mutation probabilities at equal evaluations.

``python -m gakf_tuner.ga_study --out docs/results [--quick]``

For each seed, runs the GA twice on the training scenario — probabilities set each
generation by the Lévy flight (eq. 10), and fixed at their starting values — with the
same population, generations and therefore the same number of fitness evaluations.
Writes ``ga_study.png`` (best fitness per generation, mean and 95 % CI band over seeds),
``ga_study.json`` and ``ga_study.md`` (final best fitness table).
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
from gakf_tuner.ga import GASettings, run_ga  # noqa: E402
from gakf_tuner.training import Encoding, TrainingScenario, evaluate_population  # noqa: E402


def run(quick, out_dir, seeds=None):
    """Both GA variants for every seed; write the result files; return the summary."""
    generations, population, horizon = (10, 10, 10.0) if quick else (40, 20, 30.0)
    seeds = list(range(3 if quick else 10)) if seeds is None else list(seeds)
    scenario = replace(TrainingScenario(), duration_s=horizon)
    encoding = Encoding()
    low, high = encoding.gene_bounds()
    histories = {'levy': [], 'fixed': []}
    evaluations = {}
    started = time.perf_counter()
    for seed in seeds:
        for variant in histories:
            settings = GASettings(generations=generations, population=population,
                                  fixed_probabilities=variant == 'fixed')
            result = run_ga(lambda g: evaluate_population(g, encoding, scenario), low, high,
                            settings, np.random.default_rng(seed))
            histories[variant].append(result.history['best'])
            evaluations[variant] = result.evaluations
    wall = time.perf_counter() - started
    summary = {'quick': quick, 'seeds': seeds, 'generations': generations,
               'population': population, 'horizon_s': horizon, 'evaluations': evaluations,
               'wall_s': wall, 'best_history': histories}
    for variant, runs in histories.items():
        mean, half, _ = mean_ci([r[-1] for r in runs])
        summary[f'{variant}_final_mean_m'], summary[f'{variant}_final_ci95_m'] = mean, half
    differences = np.array([levy[-1] - fixed[-1] for levy, fixed in zip(histories['levy'],
                                                           histories['fixed'])])
    summary['levy_minus_fixed_mean_m'], summary['levy_minus_fixed_ci95_m'], _ = \
        mean_ci(differences)
    write(summary, out_dir)
    return summary


def write(summary, out_dir):
    """ga_study.png, ga_study.json, ga_study.md."""
    os.makedirs(out_dir, exist_ok=True)
    figure, axes = plt.subplots(figsize=(7, 4))
    for variant, colour in (('levy', 'tab:blue'), ('fixed', 'tab:orange')):
        runs = np.array(summary['best_history'][variant])
        generation = np.arange(1, runs.shape[1] + 1)
        mean = runs.mean(axis=0)
        half = np.array([mean_ci(runs[:, g])[1] for g in range(runs.shape[1])])
        axes.plot(generation, mean, color=colour, label=f'{variant} p_c, p_m')
        axes.fill_between(generation, mean - np.nan_to_num(half), mean + np.nan_to_num(half),
                          color=colour, alpha=0.2)
    axes.set(xlabel='generation', ylabel='best fitness (pose RMSE, m)',
             title=f"GA: Lévy vs fixed probabilities ({len(summary['seeds'])} seeds, "
                   f"95 % CI)")
    axes.legend()
    axes.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(os.path.join(out_dir, 'ga_study.png'), dpi=110)
    plt.close(figure)
    with open(os.path.join(out_dir, 'ga_study.json'), 'w', encoding='utf-8') as stream:
        json.dump(summary, stream, indent=2)
    s = summary
    lines = ['# GA study: Lévy-flight vs fixed probabilities', '',
             f"Command: `scripts/experiments.sh{' --quick' if s['quick'] else ''}` — "
             f"{len(s['seeds'])} seeds, population {s['population']}, {s['generations']} "
             f"generations ({s['evaluations']['levy']} evaluations each variant), training "
             f"horizon {s['horizon_s']:g} s; wall {s['wall_s']:.0f} s on the 2-core machine.", '',
             '| variant | final best fitness (m), mean ± 95 % CI |', '|---|---|',
             f"| Lévy p_c, p_m | {s['levy_final_mean_m']:.5f} ± {s['levy_final_ci95_m']:.2g} |",
             f"| fixed p_c 0.8, p_m 0.3 | {s['fixed_final_mean_m']:.5f} ± "
             f"{s['fixed_final_ci95_m']:.2g} |", '',
             f"Paired difference (Lévy − fixed, same seed): {s['levy_minus_fixed_mean_m']:+.5f} ± "
             f"{s['levy_minus_fixed_ci95_m']:.2g} m. "
             + ('The interval contains 0: no measurable effect at this budget.'
                if abs(s['levy_minus_fixed_mean_m']) <= (s['levy_minus_fixed_ci95_m'] or 0)
                or math.isnan(s['levy_minus_fixed_ci95_m'])
                else 'The interval excludes 0.'), '', '![GA study](ga_study.png)', '']
    with open(os.path.join(out_dir, 'ga_study.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='ga_study', description=__doc__.split('\n')[0])
    parser.add_argument('--out', default='docs/results')
    parser.add_argument('--quick', action='store_true', help='3 seeds, 10 x 10, 10 s horizon')
    args = parser.parse_args(argv)
    summary = run(args.quick, args.out)
    print(f"Lévy {summary['levy_final_mean_m']:.5f} vs fixed {summary['fixed_final_mean_m']:.5f}"
          f" m; wrote {args.out}/ga_study.md in {summary['wall_s']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
