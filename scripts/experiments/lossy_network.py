#!/usr/bin/env python3
"""Formation error on a lossy, late broadcast next to the same run on a perfect one.

    scripts/experiments/lossy_network.py [--duration 40] [--seeds 0 1] [--loss 0.2]
                                         [--delay 0.1] [--jitter 0] [--scenario circle]
                                         [--predict accel|velocity] [--json FILE]

For each seed, runs ``scripts/run_formation.sh`` once nominal and once through the fault
relay (``--loss``, ``--delay``, ``--jitter``), both with the same seed, and reports each
follower's steady RMS formation error (ground truth, t >= steady_from_s) and the ratio of
the mean follower RMS, lossy / nominal. ``--predict velocity`` runs a copy of the scenario
with ``acceleration_window_s: 0`` (the followers predict the leader with its twist only),
for the comparison. Run it with the project's environment (``source scripts/env.sh``).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys

import yaml

from formation_broadcast.run_tools import scenario_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def scenario_file(args):
    """The scenario to run: the named one, or a copy without the acceleration term."""
    path = scenario_path(args.scenario)
    if args.predict == 'accel':
        return path
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data['acceleration_window_s'] = 0.0
    os.makedirs(args.out, exist_ok=True)
    copy = os.path.join(args.out, f'{data.get("scenario", "scenario")}_velocity_only.yaml')
    with open(copy, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream, sort_keys=False)
    return copy


def run(args, seed, faulty):
    """One run; returns its metrics."""
    name = f'{"lossy" if faulty else "nominal"}-{args.predict}-seed{seed}'
    folder = os.path.join(args.out, name)
    shutil.rmtree(folder, ignore_errors=True)  # this experiment owns its run folders
    command = [os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario', args.scenario_file,
               '--duration', str(args.duration), '--seed', str(seed), '--out', folder,
               '--record', 'off', '--handover', 'off']
    if faulty:
        command += ['--loss', str(args.loss), '--delay', str(args.delay),
                    '--jitter', str(args.jitter)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(40 + seed * 2 + int(faulty)))
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=env)
    with open(os.path.join(folder, 'metrics.json'), encoding='utf-8') as stream:
        return json.load(stream)


def follower_rms(metrics):
    """``{follower: steady RMS formation error (m)}``."""
    return {n: f['rms_formation_error_m'] for n, f in metrics['followers'].items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=40.0)
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1])
    parser.add_argument('--scenario', default='circle')
    parser.add_argument('--loss', type=float, default=0.2)
    parser.add_argument('--delay', type=float, default=0.1)
    parser.add_argument('--jitter', type=float, default=0.0)
    parser.add_argument('--predict', choices=['accel', 'velocity'], default='accel')
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'lossy_network'))
    parser.add_argument('--json', help='write the results here')
    args = parser.parse_args()
    args.scenario_file = scenario_file(args)
    results = {'settings': {k: v for k, v in vars(args).items()
                            if k not in ('out', 'json', 'scenario_file')},
               'runs': []}
    for seed in args.seeds:
        nominal, lossy = run(args, seed, False), run(args, seed, True)
        results['runs'].append({'seed': seed, 'nominal': follower_rms(nominal),
                                'lossy': follower_rms(lossy)})
    mean = {kind: sum(sum(r[kind].values()) / len(r[kind]) for r in results['runs'])
            / len(results['runs']) for kind in ('nominal', 'lossy')}
    results['mean_follower_rms_m'] = mean
    results['ratio_lossy_over_nominal'] = mean['lossy'] / mean['nominal']
    print(yaml.safe_dump(results, sort_keys=False))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
