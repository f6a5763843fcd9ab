#!/usr/bin/env python3
"""SIGKILL the recorder of a formation run after --kill-at s, recover the bag, measure the loss.

    scripts/experiments/recorder_kill.py [--kill-at 10] [--duration 16] [--out DIR] [--json FILE]

The loss window is the time between the kill and the last message the recovered
bag holds; the formation itself runs on without the recorder.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time

from formation_broadcast.bag import read_messages, recover
from omni_robot.results import emit_json

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--kill-at', type=float, default=10.0)
    parser.add_argument('--duration', type=float, default=16.0)
    parser.add_argument('--out', default=os.path.join(ROOT, 'runs', 'recorder_kill'))
    parser.add_argument('--json')
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)  # this experiment owns its run folder
    run = subprocess.Popen([os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--scenario',
                            'circle', '--duration', str(args.duration), '--out', args.out],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = os.path.join(args.out, 'logs', 'recorder.log')
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        if os.path.exists(log) and '; ready' in open(log, encoding='utf-8').read():
            break
        time.sleep(0.05)
    pid = next(int(line.split()[1]) for line in open(os.path.join(args.out, 'pids.tsv'))
               if line.startswith('recorder'))
    time.sleep(args.kill_at)
    os.kill(pid, signal.SIGKILL)
    killed_ns = time.time_ns()
    run.wait(timeout=args.duration + 60.0)
    saved, _ = recover(os.path.join(args.out, 'bag'), os.path.join(args.out, 'recovered'))
    times = [m[2] for m in read_messages(os.path.join(args.out, 'recovered'))]
    with open(os.path.join(args.out, 'metrics.json'), encoding='utf-8') as stream:
        metrics = json.load(stream)  # the monitor's, over the whole run: the formation ran on
    result = {'kill_after_s': args.kill_at, 'messages_saved': saved,
              'recorded_span_s': (times[-1] - times[0]) * 1e-9,
              'loss_window_s': (killed_ns - times[-1]) * 1e-9,
              'message_rate_per_s': saved / max((times[-1] - times[0]) * 1e-9, 1e-9),
              'run_exit_code': run.returncode,
              'run_duration_s': metrics['duration_s'],
              'follower_rms_m': {n: f['rms_formation_error_m']
                                 for n, f in metrics['followers'].items()},
              'missed_ticks': {n: t['missed'] for n, t in metrics['ticks'].items()}}
    emit_json(result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
