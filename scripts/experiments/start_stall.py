#!/usr/bin/env python3
"""Do other processes starting and dying stall the robots' control loops?

    scripts/experiments/start_stall.py [--starts 8] [--transport udp|shm] [--out DIR] [--json FILE]

Runs a formation (``scripts/run_formation.sh``, no recorder, no tuner) and, once its
trajectory clock started, starts an extra recorder process every 4 s, SIGKILLs it 3 s later,
``--starts`` times. Reports, per robot, the largest gaps of its ground truth (the monitor's
``ground_truth.npz``) and when they happened relative to the first start. Run it with the
project's environment (``source scripts/env.sh``); set ``OPENBLAS_NUM_THREADS`` to compare.
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

from formation_broadcast import transport
from omni_robot.results import emit_json

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RECORDER = os.path.join(ROOT, 'ros_ws', 'install', 'formation_broadcast', 'lib',
                        'formation_broadcast', 'recorder')


def wait_for_clock(out, run, timeout_s=90.0):
    """Block until the trajectory clock started (bounded)."""
    log = os.path.join(out, 'logs', 'leader_trajectory.log')
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and run.poll() is None:
        if os.path.exists(log) and 'trajectory clock started' in open(log).read():
            return
        time.sleep(0.1)
    raise RuntimeError(f'the run did not start (see {out}/logs)')


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--starts', type=int, default=8)
    parser.add_argument('--transport', choices=transport.TRANSPORTS, default='udp',
                        help="the run script's --transport (the extra recorders use the same)")
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'start_stall'))
    parser.add_argument('--json')
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)  # this experiment owns its run folder
    run = subprocess.Popen([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--duration',
                            str(10 + 4 * args.starts), '--record', 'off', '--tuner', 'off',
                            '--handover', 'off', '--transport', args.transport, '--out', args.out],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for_clock(args.out, run)
    env = dict(os.environ, **transport.for_this_process(args.transport))
    time.sleep(3.0)
    started = []
    for k in range(args.starts):
        started.append(time.time())
        extra = subprocess.Popen([RECORDER, '--ros-args', '-p',
                                  f'output:={args.out}/extra_bag_{k}'],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        time.sleep(3.0)
        extra.send_signal(signal.SIGKILL)
        extra.wait()
        time.sleep(1.0)
    run.wait(timeout=120.0)
    series = np.load(os.path.join(args.out, 'ground_truth.npz'))
    result = {'transport': args.transport,
              'starts_at_s': [round(t - started[0], 2) for t in started], 'robots': {}}
    for robot in ('leader', 'follower_1', 'follower_2'):
        t = series[f'{robot}_t']
        gaps = np.diff(t)
        worst = np.argsort(gaps)[-3:][::-1]
        result['robots'][robot] = [{'at_s': float(t[i] - started[0]), 'gap_s': float(gaps[i])}
                                   for i in worst]
    emit_json(result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
