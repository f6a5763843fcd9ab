"""Consensus study (issue 13): broadcast leader-follower (fixed gains, GA-KF-RBFNN tuner) vs
first-order consensus over a delayed, lossy network — the paper's last claim.

``python -m gakf_tuner.consensus_study [--out DIR] [--quick]`` (``scripts/results.sh --only consensus``)

Conditions: N in {3, 5, 10} robots in a single file, per-link delay tau in
{0, 20, 60, 100, 200} ms, 20 % of every link's messages lost, noise off and on
(:mod:`gakf_tuner.network_sim`). Controllers (:data:`CONTROLLERS`):

* ``broadcast_pid``: the paper's leader-follower broadcast, fixed gains;
* ``broadcast_tuner``: the same with the shipped GA-KF-RBFNN artifact adapting the gains;
* ``consensus_<topology>_<pinned>``: first-order consensus on the line or the ring, the
  leader pinned to the first follower or to all.

Every fixed-gain controller gets its gains from the same grid search (the controller study's
grid, isotropic K_P, K_I, K_D) on one tuning condition (N 5, tau 60 ms, 20 % loss, noise on,
its own seed, two runs per candidate): the worst follower's RMS formation error, mean over the
runs. The evaluation runs use other seeds. Writes ``consensus.md`` (worst follower RMS
formation error, mean ± 95 % CI over replications), ``consensus.json`` and ``consensus.png``.
"""

import argparse
import itertools
import json
import os
import sys
import time

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from gakf_tuner.artifact import load_artifact  # noqa: E402
from gakf_tuner.controller_study import GRID, mean_ci  # noqa: E402
from gakf_tuner.network_sim import NetworkCase, simulate_network  # noqa: E402

#: name -> keyword arguments of simulate_network.
CONTROLLERS = {
    'broadcast_pid': {'controller': 'broadcast'},
    'broadcast_tuner': {'controller': 'broadcast'},
    'consensus_line_first': {'controller': 'consensus', 'topology': 'line', 'pinned': 'first'},
    'consensus_ring_first': {'controller': 'consensus', 'topology': 'ring', 'pinned': 'first'},
    'consensus_line_all': {'controller': 'consensus', 'topology': 'line', 'pinned': 'all'},
    'consensus_ring_all': {'controller': 'consensus', 'topology': 'ring', 'pinned': 'all'},
}
LOSS = 0.2
TUNING_SEED = 1000
RUNS_PER_CANDIDATE = 2


def tune(name, case):
    """Grid search of isotropic fixed gains for controller ``name`` on ``case``; returns
    ``((kp, ki, kd), score_m)`` (each gain 3 values)."""
    combos = np.array(list(itertools.product(GRID['kp'], GRID['ki'], GRID['kd'])))
    repeated = np.repeat(combos, RUNS_PER_CANDIDATE, axis=0)
    gains = tuple(np.repeat(repeated[:, None, i:i + 1], 3, axis=2) for i in range(3))
    result = simulate_network(case, replications=len(repeated), seed=TUNING_SEED, gains=gains,
                              **CONTROLLERS[name])
    score = result['max_rms_m'].reshape(-1, RUNS_PER_CANDIDATE).mean(axis=1)
    best = int(np.argmin(score))
    return tuple(np.full(3, g) for g in combos[best]), float(score[best])


def run(quick, out_dir, artifact_path=None):
    """Tune, sweep every condition and controller; write the result files; return them."""
    from gakf_tuner.tuner_node import default_artifact
    artifact, _ = load_artifact(artifact_path or default_artifact())
    sizes, delays = ((3, 5), (0.0, 0.1)) if quick else ((3, 5, 10), (0.0, 0.02, 0.06, 0.1, 0.2))
    duration, replications = (12.0, 2) if quick else (40.0, 5)
    steady = 4.0 if quick else 10.0
    started = time.perf_counter()
    tuning_case = NetworkCase(robots=5, delay_s=0.06, loss=LOSS, noise=True,
                              duration_s=duration, steady_from_s=steady)
    tuned = {name: tune(name, tuning_case) for name in CONTROLLERS if name != 'broadcast_tuner'}
    rows = []
    for robots, delay, noise in itertools.product(sizes, delays, (False, True)):
        case = NetworkCase(robots=robots, delay_s=delay, loss=LOSS, noise=noise,
                           duration_s=duration, steady_from_s=steady)
        for name, options in CONTROLLERS.items():
            fixed = {'adapter_parameters': artifact} if name == 'broadcast_tuner' else \
                {'gains': tuned[name][0]}
            errors = simulate_network(case, replications=replications, seed=0, **options,
                                      **fixed)['max_rms_m']
            mean, half, count = mean_ci(errors)
            rows.append({'controller': name, 'robots': robots, 'delay_ms': 1e3 * delay,
                         'noise': noise, 'max_rms_m': mean, 'ci95_m': half, 'runs': count})
    meta = {'quick': quick, 'duration_s': duration, 'steady_from_s': steady,
            'replications': replications, 'loss': LOSS,
            'tuned_gains': {name: {'kp': g[0][0], 'ki': g[1][0], 'kd': g[2][0],
                                   'tuning_score_m': score}
                            for name, (g, score) in tuned.items()},
            'wall_s': time.perf_counter() - started}
    write(rows, meta, out_dir)
    return rows, meta


def verdict(rows):
    """Cells where the broadcast with the tuner beats every consensus, and where the fixed
    broadcast does: ``{'tuner': (wins, cells), 'pid': (wins, cells)}`` (a win: lower mean)."""
    cells = {}
    for row in rows:
        cells.setdefault((row['robots'], row['delay_ms'], row['noise']), {})[row['controller']] = \
            row['max_rms_m']
    best_consensus = [min(v for k, v in cell.items() if k.startswith('consensus'))
                      for cell in cells.values()]
    return {kind: (sum(cell[f'broadcast_{kind}'] < best for cell, best in
                       zip(cells.values(), best_consensus)), len(cells))
            for kind in ('tuner', 'pid')}


def write(rows, meta, out_dir):
    """consensus.json, consensus.md, consensus.png."""
    os.makedirs(out_dir, exist_ok=True)
    wins = verdict(rows)
    with open(os.path.join(out_dir, 'consensus.json'), 'w', encoding='utf-8') as stream:
        json.dump({'meta': meta, 'verdict': wins, 'rows': rows}, stream, indent=2)
    plot(rows, os.path.join(out_dir, 'consensus.png'))
    names = list(CONTROLLERS)
    lines = ['# Consensus study: broadcast leader-follower vs first-order consensus', '',
             f"Command: `scripts/results.sh{' --quick' if meta['quick'] else ''} --only consensus` — offline "
             f"single file on the circle, {meta['duration_s']:g} s, {meta['loss']:.0%} of every "
             f"link's messages lost, {meta['replications']} runs per cell; wall "
             f"{meta['wall_s']:.0f} s. Worst follower's RMS formation error (ground truth, "
             f"t ≥ {meta['steady_from_s']:g} s), mm, mean ± 95 % CI.", '',
             'Fixed gains (one grid search per controller on N 5, τ 60 ms, noise on, its own '
             'seed): ' + '; '.join(f"{n} K_P {g['kp']:g}, K_I {g['ki']:g}, K_D {g['kd']:g}"
                                    for n, g in meta['tuned_gains'].items()) + '.', '',
             f"Broadcast with the tuner beats the best consensus in {wins['tuner'][0]} of "
             f"{wins['tuner'][1]} cells; the fixed-gain broadcast in {wins['pid'][0]} of "
             f"{wins['pid'][1]}.", '',
             '| N | τ (ms) | noise | ' + ' | '.join(names) + ' |',
             '|---|---|---|' + '---|' * len(names)]
    for robots, delay, noise in sorted({(r['robots'], r['delay_ms'], r['noise']) for r in rows}):
        cell = {r['controller']: r for r in rows if (r['robots'], r['delay_ms'], r['noise'])
                == (robots, delay, noise)}
        lines.append(f"| {robots} | {delay:g} | {'on' if noise else 'off'} | " + ' | '.join(
            f"{1e3 * cell[n]['max_rms_m']:.2f} ± {1e3 * np.nan_to_num(cell[n]['ci95_m']):.2f}"
            for n in names) + ' |')
    lines += ['', '![consensus study](consensus.png)', '']
    with open(os.path.join(out_dir, 'consensus.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))


def plot(rows, path):
    """Worst follower error against delay: one panel per (noise, N), one line per controller."""
    sizes = sorted({r['robots'] for r in rows})
    figure, axes = plt.subplots(2, len(sizes), figsize=(4 * len(sizes), 6.5), sharey=True,
                                squeeze=False)
    for (row, noise), (col, robots) in itertools.product(enumerate((False, True)),
                                                         enumerate(sizes)):
        axis = axes[row, col]
        for name in CONTROLLERS:
            points = sorted((r['delay_ms'], 1e3 * r['max_rms_m']) for r in rows
                            if r['controller'] == name and r['robots'] == robots
                            and r['noise'] == noise)
            axis.plot(*zip(*points), marker='o', ls='-' if name.startswith('broadcast')
                      else '--', label=name)
        axis.set(title=f"N = {robots}, noise {'on' if noise else 'off'}", yscale='log',
                 xlabel='per-link delay τ (ms)')
        axis.grid(alpha=0.3, which='both')
    for axis in axes[:, 0]:
        axis.set_ylabel('worst follower RMS error (mm)')
    axes[0, 0].legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='consensus_study', description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=os.path.join('runs', 'studies'))
    parser.add_argument('--quick', action='store_true', help='N 3 and 5, 2 delays, 12 s runs')
    parser.add_argument('--artifact', default=None, help='tuner artifact (default: shipped)')
    args = parser.parse_args(argv)
    rows, meta = run(args.quick, args.out, args.artifact)
    wins = verdict(rows)
    print(f"broadcast+tuner beats the best consensus in {wins['tuner'][0]}/{wins['tuner'][1]} "
          f"cells, fixed broadcast in {wins['pid'][0]}/{wins['pid'][1]}; wrote "
          f"{args.out}/consensus.md in {meta['wall_s']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
