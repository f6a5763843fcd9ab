#!/usr/bin/env python3
"""The broadcast hop inside a formation run: a process per node against containers.

    scripts/bench/formation_hop.py --json FILE [--repeats 3] [--containers 1 2]
                                   [--scenario circle] [--duration 20] [--out DIR]

Each repeat runs ``scripts/run_formation.sh --noise on --record on`` once per layout, one
after the other (default: a process per node, ``--containers 1``, ``--containers 2``), and
reads each bag with :mod:`formation_broadcast.hop_latency`: per follower reference, its stamp
minus the stamp of the newest leader broadcast before it. That is the leader robot's step and
publish, the transport, the follower's wait for its executor and its work up to the stamp.
With ``--containers 1`` the leader robot and the followers share one process and executor,
so the hop never leaves it; ``scripts/bench/latency.py`` cannot show that, as its broadcaster
is the bench's own process. The JSON has every run's p50/p99 (ms, all followers' hops
pooled, and each follower's in ``per_follower``: in one container the followers take the
leader's broadcast one after the other) and, per repeat, each container layout's p50 and p99
over the one-process-per-node run's, with their min, median and max over the repeats
(``ratios_over_repeats``).
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys

import numpy as np

from formation_broadcast.hop_latency import hop_latencies, stamps_from_bag, summary
from omni_robot.results import emit_json

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run_hops(folder, scenario, duration, containers):
    """One recorded run into ``folder`` (replaced); ``{follower: its hops (s)}``."""
    shutil.rmtree(folder, ignore_errors=True)
    layout = [] if containers is None else ['--containers', str(containers)]
    subprocess.run([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario', scenario,
                    '--duration', str(duration), '--noise', 'on', '--record', 'on',
                    *layout, '--out', folder], check=True, stdout=subprocess.DEVNULL)
    leader, references = stamps_from_bag(os.path.join(folder, 'bag'))
    return {name: hop_latencies(leader, stamps) for name, stamps in sorted(references.items())}


def run_summary(hops):
    """The pooled p50/p99 of every follower's hops, and each follower's own."""
    return {**summary(np.concatenate(list(hops.values()))),
            'per_follower': {name: summary(values) for name, values in hops.items()}}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--containers', type=int, nargs='+', default=[1, 2])
    parser.add_argument('--scenario', default='circle')
    parser.add_argument('--duration', type=float, default=20.0)
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'formation_hop'))
    args = parser.parse_args()
    layouts = [('processes', None)] + [(f'containers_{k}', k) for k in args.containers]
    repeats = []
    for repeat in range(1, args.repeats + 1):
        runs = {name: run_summary(run_hops(os.path.join(args.out, f'{name}-{repeat}'),
                                           args.scenario, args.duration, containers))
                for name, containers in layouts}
        ratios = {f'{name}_vs_processes_{q}': runs[name][f'{q}_ms'] /
                  runs['processes'][f'{q}_ms'] for name, _ in layouts[1:] for q in ('p50', 'p99')}
        repeats.append({'runs': runs, **ratios})
        print(json.dumps(repeats[-1]), flush=True)
    over_repeats = {key: {'min': min(r[key] for r in repeats),
                          'median': statistics.median(r[key] for r in repeats),
                          'max': max(r[key] for r in repeats)}
                    for key in repeats[0] if key != 'runs'}
    emit_json({'scenario': args.scenario, 'duration_s': args.duration, 'noise': 'on',
               'machine': {'cpus': os.cpu_count()}, 'repeats': repeats,
               'ratios_over_repeats': over_repeats}, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
