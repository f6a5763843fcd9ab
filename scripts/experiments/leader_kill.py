#!/usr/bin/env python3
"""Kill the leader's robot process mid-run and measure how fast the followers stop.

    scripts/experiments/leader_kill.py [--kill-at 15] [--duration 25] [--out DIR] [--json FILE]

Runs ``scripts/run_formation.sh`` in the background, sends SIGKILL to the
leader robot at ``--kill-at`` seconds after the start, then reads the run's
``ground_truth.npz`` and reports, per follower, the time from the kill to the first
ground-truth sample after which its speed stays below 0.03 m/s (5 % of the circle's 0.61 m/s) and below 0.01 m/s. Leader
handover is off: this measures the hold (with handover the formation moves on after 1 s).
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

from omni_robot.results import emit_json

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def read_pids(path):
    """``{node: pid}`` from the run script's pids.tsv (empty while it is being written)."""
    try:
        with open(path, encoding='utf-8') as stream:
            return {n: int(p) for n, p in (line.split('\t') for line in stream if '\t' in line)}
    except FileNotFoundError:
        return {}


def stop_time(t, speed, kill_time, threshold):
    """Seconds from ``kill_time`` until ``speed`` stays below ``threshold`` (None if never)."""
    after = t > kill_time
    t, speed = t[after], speed[after]
    moving = np.flatnonzero(speed >= threshold)
    if t.size == 0 or (moving.size and moving[-1] == t.size - 1):
        return None
    first_still = 0 if moving.size == 0 else moving[-1] + 1
    return float(t[first_still] - kill_time)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--kill-at', type=float, default=15.0)
    parser.add_argument('--duration', type=float, default=25.0)
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'leader_kill'))
    parser.add_argument('--json', help='write the result here too')
    args = parser.parse_args()
    pids_file = os.path.join(args.out, 'pids.tsv')
    shutil.rmtree(args.out, ignore_errors=True)  # this experiment owns its run folder
    run = subprocess.Popen([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario',
                            'circle', '--duration', str(args.duration), '--noise', 'off',
                            '--handover', 'off', '--out', args.out],
                           stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while 'leader' not in read_pids(pids_file) and time.monotonic() < deadline:
        time.sleep(0.05)
    leader_pid = read_pids(pids_file)['leader']
    started = time.time()
    time.sleep(args.kill_at)
    os.kill(leader_pid, signal.SIGKILL)
    kill_time = time.time()
    output, _ = run.communicate(timeout=args.duration + 60.0)
    print(output, end='')
    series = np.load(os.path.join(args.out, 'ground_truth.npz'))
    result = {'kill_after_s': kill_time - started, 'followers': {}}
    for name in ('follower_1', 'follower_2'):
        t, v = series[f'{name}_t'], series[f'{name}_velocity']
        speed = np.hypot(v[:, 0], v[:, 1])
        before = speed[(t > kill_time - 1.0) & (t <= kill_time)]
        result['followers'][name] = {
            'below_0.03_m_s_after_kill_s': stop_time(t, speed, kill_time, 0.03),
            'below_0.01_m_s_after_kill_s': stop_time(t, speed, kill_time, 0.01),
            'speed_before_kill_m_s': float(before.mean()) if before.size else None,
            'max_speed_after_stop_m_s': float(speed[t > kill_time + 1.0].max())
            if np.any(t > kill_time + 1.0) else None}
    result['run_exit_code'] = run.returncode
    emit_json(result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
