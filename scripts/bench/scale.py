#!/usr/bin/env python3
"""Scale benchmark: N robots (followers in single file) plus tuner, per executor and layout.

    scripts/bench/scale.py --json FILE [--robots 3 10 25 50] [--executors single events]
                           [--layouts processes containers] [--containers 2] [--seconds 20]
                           [--repeats 1] [--transports udp shm]

Runs ``scripts/run_formation.sh`` (recorder off) for each N, executor (``OMNI_EXECUTOR``) and
layout (``processes``: one process per node; ``containers``: ``--containers K``) and Fast DDS
transport (``--transport`` of the run script, UDP by default), samples every
process's CPU time from /proc near the end, and reports the missed-tick percentage (from
metrics.json), the CPU per node kind (one process per node) or per container, the CPU per
robot (all processes' CPU / N) and the mean follower RMS formation error, with the missed ticks
of all robots per 2-s window (from the run's ground-truth stamps). ``--repeats R`` runs the
whole set R times, one set after the other, and adds the median and range of each row's figures
over the repeats (``summary``), and the machine's speed just before and after each run
(``machine_loop_ms``: ``cpu_speed.py``'s fixed loop, median of five).
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml
from formation_broadcast.run_metrics import missed_ticks_by_window

from cpu_speed import loop_ms  # scripts/bench/cpu_speed.py, beside this script

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
RATE_HZ = 50.0
#: Width (s) of the windows the missed ticks are counted in.
WINDOW_S = 2.0


def scenario_file(robots, folder):
    """A circle scenario with ``robots - 1`` followers in single file behind the leader."""
    path = os.path.join(folder, f'scale_{robots}.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({
            'scenario': f'scale_{robots}', 'duration_s': 20.0, 'rate_hz': RATE_HZ,
            'steady_from_s': 10.0, 'leader_timeout': 0.4,
            'trajectory': {'type': 'circle', 'radius': 1.75, 'omega': 0.35,
                           'heading': 0.7853981633974483},
            'formation': {'shape': 'line', 'followers': robots - 1, 'spacing': 0.8,
                          'frame': 'leader'},
            'initial_poses': {'leader': [1.25, -0.5, 0.0]}}, stream)
    return path


def cpu_seconds(pid):
    """utime + stime of a process in seconds (None once it is gone)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8') as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def machine_loop_ms():
    """Median of five timings of ``cpu_speed.py``'s fixed loop (ms): how fast the machine is
    just then (its speed moves by up to 1.9x on the development machine, docs/RESULTS.md)."""
    return statistics.median(loop_ms() for _ in range(5))


def run(robots, executor, layout, containers, seconds, folder, transport='udp'):
    """One run; returns its row."""
    out = os.path.join(folder, f'run_{robots}_{executor}_{layout}_{transport}')
    loop_before = machine_loop_ms()
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, OMNI_EXECUTOR=executor)
    packing = ['--containers', str(containers)] if layout == 'containers' else []
    process = subprocess.Popen([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario',
                                scenario_file(robots, folder), '--duration', str(seconds),
                                '--record', 'off', '--transport', transport, '--out', out,
                                *packing], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    trajectory_log = os.path.join(out, 'logs', 'leader_trajectory.log')
    deadline = time.monotonic() + 180.0
    while time.monotonic() < deadline and process.poll() is None:
        if os.path.exists(trajectory_log) and 'clock started' in open(trajectory_log).read():
            break
        time.sleep(0.2)
    started = time.monotonic()
    pids = {}
    with open(os.path.join(out, 'pids.tsv'), encoding='utf-8') as stream:
        for line in stream:
            node, pid = line.split()
            pids[node] = int(pid)
    processes = {}
    with open(os.path.join(out, 'members.tsv'), encoding='utf-8') as stream:
        for line in stream:
            node, runner = line.split()
            processes[runner] = pids[node]
    before = {n: cpu_seconds(p) for n, p in processes.items()}
    time.sleep(max(seconds - 2.0, 1.0))
    after = {n: cpu_seconds(p) for n, p in processes.items()}
    window = time.monotonic() - started
    process.wait(timeout=seconds + 120.0)
    loop_after = machine_loop_ms()
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        metrics = json.load(stream)
    cpu = {n: (after[n] - before[n]) / window for n in processes
           if before[n] is not None and after[n] is not None}

    def mean_cpu(kind):
        values = [v for n, v in cpu.items() if kind(n)]
        return sum(values) / len(values) if values else None

    expected = sum(t['expected'] for t in metrics['ticks'].values())
    missed = sum(t['missed'] for t in metrics['ticks'].values())
    follower_rms = [f['rms_formation_error_m'] for f in metrics['followers'].values()
                    if f['rms_formation_error_m'] is not None]
    truth = np.load(os.path.join(out, 'ground_truth.npz'))
    by_window = missed_ticks_by_window(
        [truth[key] for key in truth.files if key.endswith('_t') and key != 'reference_t'],
        RATE_HZ, WINDOW_S)
    return {'robots': robots, 'executor': executor, 'layout': layout, 'transport': transport,
            'processes': len(processes),
            'missed_tick_percent': 100.0 * missed / max(expected, 1),
            'worst_robot_missed_percent': max(100.0 * t['missed'] / max(t['expected'], 1)
                                              for t in metrics['ticks'].values()),
            'cpu_per_robot': mean_cpu(lambda n: n == 'leader' or (n.startswith('follower_')
                                                                 and 'formation' not in n)),
            'cpu_per_follower_logic': mean_cpu(lambda n: n.endswith('_formation')),
            'cpu_tuner': cpu.get('tuner'), 'cpu_total': sum(cpu.values()),
            'cpu_per_robot_total': sum(cpu.values()) / robots,
            'cpu_per_container': {n: v for n, v in cpu.items() if n.startswith('container_')},
            'leader_rms_m': metrics['leader']['rms_error_m'],
            'mean_follower_rms_m': (sum(follower_rms) / len(follower_rms)
                                    if follower_rms else None),
            'follower_rms_m': {name: f['rms_formation_error_m']
                               for name, f in metrics['followers'].items()},
            'missed_ticks_by_2s_window': by_window,
            'machine_loop_ms': {'before': loop_before, 'after': loop_after},
            'run_exit_code': process.returncode}


def summary(rows):
    """Per (robots, executor, layout, transport): median, min and max over the repeats of the
    missed ticks, the CPU and the mean follower RMS."""
    groups = {}
    for row in rows:
        key = (row['robots'], row['executor'], row['layout'], row.get('transport', 'udp'))
        groups.setdefault(key, []).append(row)
    result = []
    for (robots, executor, layout, transport), group in groups.items():
        entry = {'robots': robots, 'executor': executor, 'layout': layout,
                 'transport': transport, 'runs': len(group)}
        for key in ('missed_tick_percent', 'cpu_total', 'mean_follower_rms_m'):
            values = [row[key] for row in group if row[key] is not None]
            entry[key] = ({'median': float(np.median(values)), 'min': min(values),
                           'max': max(values)} if values else None)
        result.append(entry)
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--robots', type=int, nargs='+', default=[3, 10, 25])
    parser.add_argument('--executors', nargs='+', default=['single', 'events'])
    parser.add_argument('--layouts', nargs='+', default=['processes', 'containers'],
                        choices=['processes', 'containers'])
    parser.add_argument('--containers', type=int, default=2, help='K of --containers')
    parser.add_argument('--transports', nargs='+', default=['udp'], choices=['udp', 'shm'],
                        help="run_formation.sh's --transport")
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--repeats', type=int, default=1,
                        help='run the whole set this many times, one set after the other')
    args = parser.parse_args()
    folder = tempfile.mkdtemp(prefix='scale_')
    rows = []
    for repeat in range(1, args.repeats + 1):
        for robots in args.robots:
            for executor in args.executors:
                for layout in args.layouts:
                    for transport in args.transports:
                        rows.append({'repeat': repeat, **run(
                            robots, executor, layout, args.containers, args.seconds, folder,
                            transport)})
                        print(json.dumps(rows[-1]), flush=True)
    report = {'rows': rows, 'summary': summary(rows), 'seconds': args.seconds,
              'cpus': os.cpu_count(), 'containers': args.containers, 'repeats': args.repeats,
              'target': '25 robots at 50 Hz with <= 5 % missed ticks on 2 cores '
                        '(--containers 2)'}
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump(report, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
