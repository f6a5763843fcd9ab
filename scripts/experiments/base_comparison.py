#!/usr/bin/env python3
"""The formation with the built-in plant (``--base sim``) and behind cmd_vel/odom
(``--base external``: base_sim + robot node), side by side, same seeds.

    scripts/experiments/base_comparison.py [--scenario circle] [--duration 40] [--seeds 1]
                                           [--out runs/base_comparison] [--json FILE] [--reuse]

For noise off and on and every seed, runs ``scripts/run_formation.sh`` with each base and prints
leader and follower RMS errors (ground truth, from ``metrics.json``), missed ticks, and the
external/sim ratios (issue 16's target: within 1.5x, missed ticks <= 2 %). A run whose script
exits non-zero but whose monitor wrote its metrics (a node that had to be killed at shutdown)
is kept, with its exit code in the row; ``--reuse`` summarises a run folder that already has
its metrics instead of running it again.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASES = ('sim', 'external')


def run(scenario, base, noise, seed, duration, out, reuse=False):
    """One run; returns ``(metrics, exit code)`` (None for a reused folder)."""
    folder = os.path.join(out, f'{scenario}-noise-{noise}-seed-{seed}-{base}')
    metrics_path = os.path.join(folder, 'metrics.json')
    code = None
    if not (reuse and os.path.exists(metrics_path)):
        shutil.rmtree(folder, ignore_errors=True)  # this experiment owns its run folders
        code = subprocess.run([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario',
                               scenario, '--duration', str(duration), '--noise', noise,
                               '--seed', str(seed), '--base', base, '--record', 'off',
                               '--out', folder], stdout=subprocess.DEVNULL).returncode
    if not os.path.exists(metrics_path):
        raise SystemExit(f'{folder}: the run wrote no metrics.json (exit code {code})')
    with open(metrics_path, encoding='utf-8') as stream:
        return json.load(stream), code


def summary(metrics):
    """Leader RMS, mean follower RMS (m) and the worst robot's missed-tick fraction."""
    followers = [f['rms_formation_error_m'] for f in metrics['followers'].values()]
    missed = max(t['missed'] / max(t['expected'], 1) for t in metrics['ticks'].values())
    return {'leader_rms_m': metrics['leader']['rms_error_m'],
            'follower_rms_m': sum(followers) / len(followers), 'max_missed_fraction': missed}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='circle')
    parser.add_argument('--duration', type=float, default=40.0)
    parser.add_argument('--seeds', type=int, default=1)
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'base_comparison'))
    parser.add_argument('--json', help='write the table here')
    parser.add_argument('--reuse', action='store_true',
                        help='summarise run folders that already have metrics.json')
    args = parser.parse_args()
    rows = []
    for noise in ('off', 'on'):
        for seed in range(1, args.seeds + 1):
            runs = {base: run(args.scenario, base, noise, seed, args.duration, args.out,
                              args.reuse) for base in BASES}
            cell = {base: summary(metrics) for base, (metrics, _) in runs.items()}
            ratios = {key: cell['external'][key] / cell['sim'][key]
                      for key in ('leader_rms_m', 'follower_rms_m')}
            rows.append({'noise': noise, 'seed': seed, **cell, 'external_over_sim': ratios,
                         'exit_codes': {base: code for base, (_, code) in runs.items()}})
    print('| noise | seed | leader RMS sim / external (mm) | follower RMS sim / external (mm) '
          '| ratio leader / follower | missed ticks sim / external |')
    print('|---|---|---|---|---|---|')
    for r in rows:
        s, e, q = r['sim'], r['external'], r['external_over_sim']
        print(f"| {r['noise']} | {r['seed']} | {1e3 * s['leader_rms_m']:.2f} / "
              f"{1e3 * e['leader_rms_m']:.2f} | {1e3 * s['follower_rms_m']:.2f} / "
              f"{1e3 * e['follower_rms_m']:.2f} | {q['leader_rms_m']:.2f} / "
              f"{q['follower_rms_m']:.2f} | {100 * s['max_missed_fraction']:.1f} % / "
              f"{100 * e['max_missed_fraction']:.1f} % |")
    for r in rows:
        for base, code in r['exit_codes'].items():
            if code:
                print(f"noise {r['noise']}, seed {r['seed']}, {base}: run_formation.sh exited "
                      f"{code} (metrics kept; its logs say which node)")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump({'scenario': args.scenario, 'duration_s': args.duration, 'rows': rows},
                      stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
