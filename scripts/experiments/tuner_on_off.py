#!/usr/bin/env python3
"""Formation runs with the gain tuner adapting vs fixed at the artifact's initial gains.

    scripts/experiments/tuner_on_off.py [--duration 40] [--scenarios circle circle_mismatch]
                                        [--out runs/tuner_on_off] [--json FILE]

For each scenario, runs ``scripts/run_formation.sh`` with ``--tuner on``, ``--tuner fixed``
(adaptation off) and ``--tuner off`` (no tuner: the robots' default gains), and prints a table
of leader and follower errors from each run's ``metrics.json``.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODES = ('on', 'fixed', 'off')


def run_formation(folder, *arguments):
    """One ``scripts/run_formation.sh`` run into ``folder`` (replaced: the experiment owns
    its run folders); returns its metrics.json."""
    shutil.rmtree(folder, ignore_errors=True)
    subprocess.run([os.path.join(ROOT, 'scripts', 'run_formation.sh'), *arguments,
                    '--out', folder], check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(folder, 'metrics.json'), encoding='utf-8') as stream:
        return json.load(stream)


def run(scenario, mode, duration, out):
    """One run; returns its metrics."""
    return run_formation(os.path.join(out, f'{scenario}-tuner-{mode}'), '--scenario', scenario,
                         '--duration', str(duration), '--tuner', mode)


def row(scenario, mode, metrics):
    """Table row: leader settling/RMS and follower RMS in mm."""
    followers = metrics['followers']
    rms = ' / '.join(f"{f['rms_formation_error_m'] * 1e3:.2f}" for f in followers.values())
    leader = metrics['leader']
    settle = leader['settling_time_s']
    return (f"| {scenario} | {mode} | {'never' if settle is None else f'{settle:.2f}'} | "
            f"{leader['rms_error_m'] * 1e3:.2f} | {rms} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=40.0)
    parser.add_argument('--scenarios', nargs='+', default=['circle', 'circle_mismatch'])
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'tuner_on_off'))
    parser.add_argument('--json', help='write all metrics here')
    args = parser.parse_args()
    results = {s: {m: run(s, m, args.duration, args.out) for m in MODES} for s in args.scenarios}
    print('| scenario | tuner | leader settling (s) | leader RMS (mm) | follower RMS (mm) |')
    print('|---|---|---|---|---|')
    for scenario, modes in results.items():
        for mode, metrics in modes.items():
            print(row(scenario, mode, metrics))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
