"""Delay study (issue 6): broadcast leader-follower vs a consensus-style directed chain.

``python -m gakf_tuner.delay_study [--out DIR] [--quick]`` (``scripts/results.sh --only delay``)

A single file of N robots on the paper's circle; every robot hears its target's broadcast
``tau`` late (per hop). Broadcast: every follower targets the leader (one hop). Chain: follower
k targets robot k-1, so the leader's motion needs k hops. Each with and without moving the
delayed broadcast forward along its velocity (what the follower node does). Writes
``delay_study.md``, ``delay_study.json`` and ``delay_study.png`` (formation error vs tau and N).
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

from gakf_tuner.formation_sim import simulate_delayed_formation  # noqa: E402

TOPOLOGIES = ('broadcast', 'chain')


def run(quick, out_dir):
    """Sweep tau and N; write the result files; return the rows."""
    delays = (0.0, 0.1) if quick else (0.0, 0.02, 0.06, 0.1, 0.2)  # whole 20 ms steps
    sizes = (3, 5) if quick else (3, 5, 10)
    duration = 15.0 if quick else 40.0
    started = time.perf_counter()
    rows = []
    for topology, robots, delay, predict in itertools.product(TOPOLOGIES, sizes, delays,
                                                              (True, False)):
        result = simulate_delayed_formation(topology, robots, delay, duration_s=duration,
                                            predict=predict)
        rows.append({'topology': topology, 'robots': robots, 'delay_ms': 1e3 * delay,
                     'predict': predict, **result})
    meta = {'quick': quick, 'duration_s': duration, 'wall_s': time.perf_counter() - started}
    write(rows, meta, out_dir)
    return rows, meta


def write(rows, meta, out_dir):
    """delay_study.json, .md, .png."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, 'delay_study.json'), 'w', encoding='utf-8') as stream:
        json.dump({'meta': meta, 'rows': rows}, stream, indent=2)
    sizes = sorted({r['robots'] for r in rows})
    figure, axes = plt.subplots(1, len(sizes), figsize=(4 * len(sizes), 3.5), sharey=True)
    for axis, robots in zip(np.atleast_1d(axes), sizes):
        for topology, predict in itertools.product(TOPOLOGIES, (True, False)):
            points = [(r['delay_ms'], r['max_rms_m']) for r in rows if r['robots'] == robots
                      and r['topology'] == topology and r['predict'] == predict]
            axis.plot(*zip(*points), marker='o', ls='-' if predict else '--',
                      label=f"{topology}{'' if predict else ', no prediction'}")
        axis.set(title=f'N = {robots}', xlabel='per-hop delay τ (ms)', yscale='log')
        axis.grid(alpha=0.3, which='both')
    np.atleast_1d(axes)[0].set_ylabel('worst follower RMS formation error (m)')
    np.atleast_1d(axes)[0].legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(os.path.join(out_dir, 'delay_study.png'), dpi=110)
    plt.close(figure)
    lines = ['# Delay study: broadcast leader-follower vs directed chain', '',
             f"Command: `scripts/results.sh{' --quick' if meta['quick'] else ''} --only delay` — offline "
             f"single-file formation on the circle, {meta['duration_s']:g} s, noise off, fixed "
             f"gains; wall {meta['wall_s']:.0f} s. Worst follower RMS formation error "
             '(ground truth, t ≥ 10 s), in mm.', '',
             '| N | τ (ms) | broadcast | chain | broadcast, no prediction | chain, no prediction |',
             '|---|---|---|---|---|---|']
    for robots in sizes:
        for delay in sorted({r['delay_ms'] for r in rows}):
            cell = {(r['topology'], r['predict']): r['max_rms_m'] * 1e3 for r in rows
                    if r['robots'] == robots and r['delay_ms'] == delay}
            lines.append(f"| {robots} | {delay:g} | {cell[('broadcast', True)]:.2f} | "
                         f"{cell[('chain', True)]:.2f} | {cell[('broadcast', False)]:.2f} | "
                         f"{cell[('chain', False)]:.2f} |")
    lines += ['', '![delay study](delay_study.png)', '']
    with open(os.path.join(out_dir, 'delay_study.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='delay_study', description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=os.path.join('runs', 'studies'))
    parser.add_argument('--quick', action='store_true')
    args = parser.parse_args(argv)
    rows, meta = run(args.quick, args.out)
    print(f"wrote {len(rows)} rows to {args.out}/delay_study.md in {meta['wall_s']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
