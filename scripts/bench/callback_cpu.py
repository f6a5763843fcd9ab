#!/usr/bin/env python3
"""Thread CPU time per callback in a formation run, per process: where a container's time goes.

    scripts/bench/callback_cpu.py --json FILE [--robots 25] [--containers 2] [--seconds 20]

Runs the scale benchmark's scenario (``scale.py``: followers in single file, tuner on, recorder
off) through ``scripts/run_formation.sh --containers K`` with ``callback_cpu/sitecustomize.py``
on the path, which adds up every callback's calls and thread CPU time in each process. Reports,
per process with callbacks, its main thread's CPU time, the callbacks' total and each callback's
calls and microseconds a call, costliest first, and the run's missed ticks.
"""

import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from scale import ROOT, scenario_file  # noqa: E402 - scripts/bench/scale.py, beside this script


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--robots', type=int, default=25)
    parser.add_argument('--containers', type=int, default=2)
    parser.add_argument('--seconds', type=float, default=20.0)
    args = parser.parse_args()
    folder = tempfile.mkdtemp(prefix='callback_cpu_')
    out = os.path.join(folder, 'run')
    prefix = os.path.join(folder, 'cpu')
    env = dict(os.environ, OMNI_CALLBACK_CPU=prefix,
               PYTHONPATH=os.pathsep.join([os.path.join(HERE, 'callback_cpu'),
                                           os.environ.get('PYTHONPATH', '')]))
    subprocess.run([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario',
                    scenario_file(args.robots, folder), '--duration', str(args.seconds),
                    '--record', 'off', '--out', out, '--containers', str(args.containers)],
                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        ticks = json.load(stream)['ticks'].values()
    processes = []
    for path in sorted(glob.glob(prefix + '.*.json')):
        with open(path, encoding='utf-8') as stream:
            data = json.load(stream)
        callbacks = sorted(data['callbacks'].items(), key=lambda kv: -kv[1]['cpu_s'])
        processes.append({
            'main_thread_cpu_s': data['main_thread_cpu_s'],
            'callbacks_cpu_s': sum(c['cpu_s'] for _, c in callbacks),
            'callbacks': [{'callback': name, 'calls': c['calls'], 'cpu_s': c['cpu_s'],
                           'us_per_call': 1e6 * c['cpu_s'] / max(c['calls'], 1)}
                          for name, c in callbacks]})
    processes.sort(key=lambda p: -p['main_thread_cpu_s'])
    report = {'robots': args.robots, 'containers': args.containers, 'seconds': args.seconds,
              'missed_tick_percent': 100.0 * sum(t['missed'] for t in ticks)
              / max(sum(t['expected'] for t in ticks), 1),
              'processes': processes}
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump(report, stream, indent=2)
    for process in processes[:args.containers]:
        print(f"main thread {process['main_thread_cpu_s']:.2f} s, callbacks "
              f"{process['callbacks_cpu_s']:.2f} s")
        for entry in process['callbacks'][:8]:
            print(f"  {entry['cpu_s']:7.3f} s {entry['calls']:7d} calls "
                  f"{entry['us_per_call']:8.1f} us  {entry['callback']}")
    print(f"missed ticks {report['missed_tick_percent']:.2f} %")
    shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
