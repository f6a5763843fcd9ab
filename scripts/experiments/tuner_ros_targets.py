#!/usr/bin/env python3
"""Issue 12's two ROS comparisons, run and written to JSON.

    scripts/experiments/tuner_ros_targets.py [--seeds 1 2 3] [--out runs/tuner_ros_targets]
                                             [--daisy-json FILE] [--daisy-duration S]
                                             [--wear-json FILE]

1. The paper's noisy daisy (``scripts/run_formation.sh --scenario daisy --noise on --seed N``)
   with ``--tuner on`` and ``--tuner off`` for each seed: mean leader and follower RMS
   (the runs' ``metrics.json``).
2. ``circle_wear`` (every wheel radius -20 % at trajectory time 20 s), noise off, ``--tuner on``
   and ``--tuner fixed``: leader and follower RMS over trajectory time 10-20, 22-30 and 32-40 s
   (``window_rms.py``); the target is the leader's 32-40 s RMS adapting at most 30 % of fixed.

Each comparison runs when its file is given (``--daisy-json``, ``--wear-json``).
"""

import argparse
import os
import sys

import numpy as np

from omni_robot.results import emit_json

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from tuner_on_off import run_formation as run  # noqa: E402
from window_rms import window_rms  # noqa: E402

WINDOWS = ((10.0, 20.0), (22.0, 30.0), (32.0, 40.0))


def daisy(seeds, out, duration=None):
    """The noisy daisy, tuner on and off per seed, and the means."""
    runs, means = {}, {}
    for mode in ('on', 'off'):
        leader, followers = [], []
        for seed in seeds:
            arguments = ('--scenario', 'daisy', '--noise', 'on', '--seed', str(seed),
                         '--tuner', mode) + (('--duration', f'{duration:g}') if duration else ())
            metrics = run(os.path.join(out, f'daisy-seed{seed}-tuner-{mode}'), *arguments)
            follower = {name: f['rms_formation_error_m']
                        for name, f in metrics['followers'].items()}
            runs[f'tuner_{mode}_seed_{seed}'] = {
                'command': 'scripts/run_formation.sh ' + ' '.join(arguments),
                'leader_rms_m': metrics['leader']['rms_error_m'], 'follower_rms_m': follower}
            leader.append(metrics['leader']['rms_error_m'])
            followers.append(np.mean(list(follower.values())))
        means[f'tuner_{mode}'] = {'leader_rms_m': float(np.mean(leader)),
                                  'follower_rms_m': float(np.mean(followers))}
    on, off = means['tuner_on'], means['tuner_off']
    met = on['leader_rms_m'] <= off['leader_rms_m'] and on['follower_rms_m'] <= off['follower_rms_m']
    return {'runs': runs, 'means': means, 'target_met': bool(met)}


def wear(out):
    """circle_wear noise off, tuner adapting vs fixed, RMS per window."""
    result = {}
    for mode in ('on', 'fixed'):
        folder = os.path.join(out, f'circle_wear-tuner-{mode}')
        run(folder, '--scenario', 'circle_wear', '--noise', 'off', '--tuner', mode)
        result[f'tuner_{mode}'] = window_rms(folder, WINDOWS)
    late = '32-40'
    ratio = result['tuner_on']['leader'][late] / result['tuner_fixed']['leader'][late]
    return {'commands': 'scripts/run_formation.sh --scenario circle_wear --noise off '
                        '--tuner on|fixed', 'windows': result,
            'leader_32_40_ratio': float(ratio), 'target_met': bool(ratio <= 0.30)}


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3])
    parser.add_argument('--out', default=os.path.join('runs', 'tuner_ros_targets'))
    parser.add_argument('--daisy-json', help='write the daisy comparison here')
    parser.add_argument('--daisy-duration', type=float,
                        help="seconds of each daisy run (default: the scenario's 40)")
    parser.add_argument('--wear-json', help='write the circle_wear comparison here')
    args = parser.parse_args(argv)
    if not (args.daisy_json or args.wear_json):
        parser.error('give --daisy-json, --wear-json or both: each names the comparison to run')
    if args.daisy_json:
        result = daisy(args.seeds, args.out, args.daisy_duration)
        on, off = result['means']['tuner_on'], result['means']['tuner_off']
        print(f"noisy daisy, seeds {args.seeds}: tuner on {on['leader_rms_m'] * 1e3:.2f} / "
              f"{on['follower_rms_m'] * 1e3:.2f} mm, off {off['leader_rms_m'] * 1e3:.2f} / "
              f"{off['follower_rms_m'] * 1e3:.2f} mm (leader / follower)")
        emit_json(result, args.daisy_json)
    if args.wear_json:
        worn = wear(args.out)
        print(f"circle_wear leader 32-40 s: adapting / fixed = {worn['leader_32_40_ratio']:.2f}")
        emit_json(worn, args.wear_json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
