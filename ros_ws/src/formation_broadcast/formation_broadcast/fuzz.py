"""Fuzz run: a live formation under a stream of bad and forged messages, judged from its bag.

``scripts/fuzz.sh [--scenario circle] [--duration 40] [--warmup 15] [--fuzz-seconds 8]
[--rate 180] [--seed 1] [--kill-leader off|on] [--hold-limit 0.5] [--bound 0.05] [--out DIR]``

Runs ``scripts/run_formation.sh`` (noise off) and, from ``--warmup`` seconds of trajectory
time on (the fuzzer process is started as soon as the trajectory clock started, and waits),
the fuzzer node (:mod:`formation_broadcast.fuzzer_node`) for
``--fuzz-seconds`` at ``--rate`` messages per second on the broadcast and every robot's
reference and gains. With ``--kill-leader on`` the leader robot is SIGKILLed when the fuzz
starts, while the fuzz keeps naming it. Judged from the bag, the logs and the run's exit:

* ``finite``, ``speed``: no non-finite robot output, no robot faster than its wheels allow;
* ``deviation`` (leader alive): every follower within ``--bound`` of its slot and the leader
  within ``--bound`` of its reference during the fuzz, and again ``--recovery`` s after it;
* ``hold`` (leader killed): each follower holds within ``--hold-limit`` (0.5 s) of the
  leader's last broadcast, as when the leader dies silently (its ``leader_timeout`` plus a
  tick and the loaded machine's scheduling);
* ``rate``: the fuzzer sent at least 150 messages per second;
* ``report``: the run's report was written and lists the skipped messages;
* ``exits``: the run script exited 0 and every process cleanly (the killed leader aside).

Writes ``DIR/fuzz.json``; exits 0 only if every check passed.
"""

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import yaml

from formation_broadcast import bag_checks
from formation_broadcast.bag_checks import Check
from formation_broadcast.chaos import (check_exits, clock_started, kill_node, robot_limits,
                                       root, trajectory_origin, wait_for)
from formation_broadcast.scenario import LEADER
from formation_broadcast.transport import for_this_process

#: Topics only the robots publish (the fuzzer never writes them).
ROBOT_OUTPUTS = ('/ground_truth', '/wheel_speeds', '/cmd')
#: ``[WARN] [1797366681.500698928] [follower_1_formation]: ... holding at``
HOLD_LINE = re.compile(r'\[(\d+\.\d+)\] \[[^\]]+\]: leader .* holding at')


def executable(package, name):
    """``ros2 run`` where it exists, else the installed executable it would run."""
    if shutil.which('ros2'):
        return ['ros2', 'run', package, name]
    return [os.path.join(root(), 'ros_ws', 'install', package, 'lib', package, name)]


def start_run(args):
    """Start the run script in its own process group."""
    command = [os.path.join(root(), 'scripts', 'run_formation.sh'), '--scenario', args.scenario,
               '--duration', str(args.duration), '--noise', 'off', '--seed', str(args.seed),
               '--out', args.out]
    log = open(os.path.join(args.out, 'run.log'), 'w', encoding='utf-8')
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def start_fuzzer(args, robots, start_at):
    """Start the fuzzer, which fuzzes from the clock time ``start_at`` (s); returns its process
    once it is ready."""
    output = os.path.join(args.out, 'fuzzer.json')
    command = executable('formation_broadcast', 'formation_fuzzer') + [
        '--ros-args', '-p', f'robots:={json.dumps(robots)}', '-p', f'rate_hz:={args.rate}',
        '-p', f'duration:={args.fuzz_seconds}', '-p', f'seed:={args.seed}',
        '-p', f'start_at:={start_at:.3f}', '-p', f'output:={output}']
    env = dict(os.environ, **for_this_process('udp'))
    with open(fuzzer_log(args), 'w', encoding='utf-8') as log:
        fuzzer = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)
    if not wait_for(lambda: 'ready' in read_log(args), 60.0, fuzzer):
        raise RuntimeError(f'the fuzzer did not start (see {fuzzer_log(args)})')
    return fuzzer


def fuzzer_log(args):
    """Path of the fuzzer's log."""
    return os.path.join(args.out, 'logs', 'fuzzer.log')


def read_log(args):
    """The fuzzer's log so far."""
    with open(fuzzer_log(args), encoding='utf-8') as stream:
        return stream.read()


def finish_fuzzer(args, fuzzer, start_at):
    """Wait for the fuzzer's end; returns its counts and the clock times of its first and last
    message (``started_s``, ``last_message_s``)."""
    wait_for(lambda: 'done' in read_log(args),
             max(0.0, start_at - time.time()) + args.fuzz_seconds + 30.0, fuzzer)
    fuzzer.send_signal(signal.SIGINT)
    fuzzer.wait(timeout=30.0)
    with open(os.path.join(args.out, 'fuzzer.json'), encoding='utf-8') as stream:
        return json.load(stream)


def hold_times(out, followers, last_broadcast_s):
    """Per follower: ``(seconds from the leader's last broadcast to its first hold after it,
    its leader_timeout)`` from its log and parameter file."""
    result = {}
    for follower in followers:
        with open(os.path.join(out, 'logs', f'{follower}_formation.log'),
                  encoding='utf-8') as stream:
            holds = [float(m.group(1)) for m in map(HOLD_LINE.search, stream) if m]
        with open(os.path.join(out, 'params', f'{follower}_formation.yaml'),
                  encoding='utf-8') as stream:
            timeout = yaml.safe_load(stream)['/**']['ros__parameters']['leader_timeout']
        later = [t for t in holds if t > last_broadcast_s]
        result[follower] = (later[0] - last_broadcast_s if later else None, timeout)
    return result


def window_max(grid, errors, start_s, end_s):
    """Largest error per robot over ``[start_s, end_s]`` and when, as ``(errors, times)``
    (error inf: no slot; None: no sample)."""
    worst, when = {}, {}
    for robot, error in errors.items():
        inside = (grid >= start_s) & (grid <= end_s) & ~np.isnan(error)
        if not inside.any():
            worst[robot] = when[robot] = None
            continue
        k = np.flatnonzero(inside)[np.argmax(error[inside])]
        worst[robot], when[robot] = float(error[k]), float(grid[k])
    return worst, when


def check_deviation(data, start_s, end_s, args):
    """``deviation``: every robot within the bound during the fuzz and after recovery; the
    details say when each robot was worst (s from the fuzz start), how many leader changes
    there were and each robot's longest tick gap."""
    grid = np.arange(start_s - 1.0, end_s + args.recovery + 5.0, 0.02)
    errors = bag_checks.slot_errors(data.truth, data.references,
                                    bag_checks.offsets_of(data.run_info),
                                    bag_checks.leader_timeline(data.changes), grid)
    during, during_at = window_max(grid, errors, start_s, end_s)
    after, after_at = window_max(grid, errors, end_s + args.recovery,
                                 end_s + args.recovery + 5.0)
    passed = all(v is not None and v < args.bound
                 for v in list(during.values()) + list(after.values()))
    return Check('deviation', passed, {
        'bound_m': args.bound, 'during_fuzz_max_m': during, 'after_recovery_max_m': after,
        'worst_at_s_from_fuzz_start': {
            'during': {r: None if t is None else t - start_s for r, t in during_at.items()},
            'after': {r: None if t is None else t - start_s for r, t in after_at.items()}},
        'leader_changes': len(data.changes),
        'longest_tick_gap_s': longest_gaps(data.truth, grid[0], grid[-1])})


def longest_gaps(truth, start_s, end_s):
    """Per robot, the longest time (s) between two ground-truth stamps in ``[start_s, end_s]``:
    a robot whose process was starved shows it there, its errors from the fuzz or not."""
    gaps = {}
    for robot, series in truth.items():
        times = series.times[(series.times >= start_s) & (series.times <= end_s)]
        gaps[robot] = float(np.diff(times).max()) if times.size > 1 else None
    return gaps


def check_report(out):
    """``report``: summary.md written, and its metrics list the skipped messages."""
    path = os.path.join(out, 'report', 'metrics.json')
    if not os.path.exists(path):
        return Check('report', False, {'written': False})
    with open(path, encoding='utf-8') as stream:
        skipped = json.load(stream).get('skipped_messages', {})
    total = sum(sum(reasons.values()) for reasons in skipped.values())
    return Check('report', total > 0 and os.path.exists(os.path.join(out, 'report',
                                                                      'summary.md')),
                 {'skipped_messages': total, 'by_topic': skipped})


def judge(args, started, ended, sent, run_status, killed):
    """Every check of the fuzz run."""
    data = bag_checks.load_bag(os.path.join(args.out, 'bag'))
    robots = list(data.truth)
    outputs = {t: n for t, n in data.non_finite.items() if t.endswith(ROBOT_OUTPUTS)}
    checks = [bag_checks.check_finite(outputs),
              bag_checks.check_speed(data.truth, data.wheels, robot_limits(args.out, robots))]
    followers = [r for r in robots if r != LEADER]
    if killed is None:
        checks.append(check_deviation(data, started, ended, args))
    else:
        last = float(data.truth[LEADER].times[-1])
        holds = hold_times(args.out, followers, last)
        passed = all(h is not None and h <= args.hold_limit for h, _ in holds.values())
        checks.append(Check('hold', passed, {
            'after_last_broadcast_s': {f: h for f, (h, _) in holds.items()},
            'limit_s': args.hold_limit,
            'leader_timeout_s': {f: timeout for f, (_, timeout) in holds.items()},
            'kill_after_last_broadcast_s': killed[0] - last}))
    rate = sent['total'] / args.fuzz_seconds
    checks.append(Check('rate', rate >= 150.0, {'messages_per_s': rate, 'sent': sent['total']}))
    checks.append(check_report(args.out))
    exits = check_exits(args.out, set() if killed is None else {killed[1]})
    if killed is None:
        exits = Check('exits', exits.passed and run_status == 0,
                      {**exits.details, 'run_status': run_status})
    checks.append(exits)
    return checks


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='fuzz', description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='circle')
    parser.add_argument('--duration', type=float, default=40.0, help='run time (s)')
    parser.add_argument('--warmup', type=float, default=15.0, help='fuzz starts after (s)')
    parser.add_argument('--fuzz-seconds', type=float, default=8.0, help='fuzz length (s)')
    parser.add_argument('--rate', type=float, default=180.0, help='bad messages per second')
    parser.add_argument('--seed', type=int, default=1, help='seed of the fuzzer and the run')
    parser.add_argument('--kill-leader', choices=['on', 'off'], default='off',
                        help='SIGKILL the leader robot when the fuzz starts')
    parser.add_argument('--bound', type=float, default=0.05, help='largest deviation (m)')
    parser.add_argument('--hold-limit', type=float, default=0.5,
                        help='with --kill-leader on: followers hold within (s) of the last '
                             "genuine leader broadcast")
    parser.add_argument('--recovery', type=float, default=2.0,
                        help='judged again this long after the fuzz (s)')
    parser.add_argument('--out', required=True, help='run folder')
    args = parser.parse_args(argv)
    if args.warmup + args.fuzz_seconds + args.recovery + 5.0 > args.duration:
        parser.error('--warmup + --fuzz-seconds + --recovery + 5 s must fit in --duration')
    return args


def main(argv=None):
    """Command-line entry point; returns 0 if every check passed."""
    args = parse_args(argv)
    if os.path.exists(os.path.join(args.out, 'bag')):
        print(f'fuzz: {args.out}/bag exists; choose another --out', file=sys.stderr)
        return 2
    os.makedirs(os.path.join(args.out, 'logs'), exist_ok=True)
    process = start_run(args)
    killed = None
    try:
        if not wait_for(lambda: clock_started(args.out), 90.0, process):
            raise RuntimeError(f'the run did not start (see {args.out}/run.log)')
        robots = [row.split('\t')[0] for row in open(os.path.join(args.out, 'nodes.tsv'))
                  if row.split('\t')[2] == 'robot']
        # Started now, so that its start-up (seconds on a loaded machine) overlaps the warm-up.
        start_at = trajectory_origin(args.out) + args.warmup
        fuzzer = start_fuzzer(args, robots, start_at)
        if args.kill_leader == 'on':
            wait_for(lambda: 'fuzzing started' in read_log(args), start_at - time.time() + 30.0,
                     fuzzer)
            wait_for(lambda: False, 1.0, fuzzer)  # its publishers matched: the forging is on
            killed = kill_node(args.out, LEADER)
            print(f'[fuzz] killed {LEADER} (pid {killed[1]})', flush=True)
        sent = finish_fuzzer(args, fuzzer, start_at)
        started, ended = sent['started_s'], sent['last_message_s']
        if started is None or ended is None:
            raise RuntimeError(f'the fuzzer sent nothing (see {fuzzer_log(args)})')
        print(f'[fuzz] sent {sent["total"]} bad messages in {ended - started:.1f} s, from '
              f'{started - start_at + args.warmup:.2f} s of trajectory time', flush=True)
        run_status = process.wait(timeout=args.duration + 180.0)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            process.wait(timeout=60.0)
    checks = judge(args, started, ended, sent, run_status, killed)
    report = {'settings': vars(args), 'fuzz_clock_s': [started, ended],
              'checks': {c.name: {'passed': c.passed, **c.details} for c in checks}}
    with open(os.path.join(args.out, 'fuzz.json'), 'w', encoding='utf-8') as stream:
        json.dump(report, stream, indent=2, default=float)
    for c in checks:
        print(f'[fuzz] {c.name:<9} {"pass" if c.passed else "FAIL"}  '
              f'{json.dumps(c.details, default=float)[:300]}')
    passed = all(c.passed for c in checks)
    print(f'[fuzz] {"PASSED" if passed else "FAILED"}; report {args.out}/fuzz.json')
    return 0 if passed else 1


if __name__ == '__main__':
    sys.exit(main())
