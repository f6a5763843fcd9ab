"""Chaos run: a formation under seeded node kills and broadcast faults, judged from its bag.

``scripts/chaos.sh [--scenario circle] [--duration 60] [--seed 1] [--kills 4]
[--kill-leader on|off] [--loss 0.2] [--delay 0.1] [--jitter 0] [--bound 0.05] [--out DIR]``

Runs ``scripts/run_formation.sh --respawn on`` (optionally through the fault relay) and,
once the trajectory clock started, SIGKILLs ``--kills`` processes picked with the seed
among the follower logic nodes, the tuner and the trajectory generator, one per slot of
``--spacing`` seconds after a ``--warmup``; the run script restarts each. With
``--kill-leader on`` the leader robot is killed last and not restarted: a follower takes
over. At the end the bag is checked (:mod:`formation_broadcast.bag_checks`): no NaN, no
robot faster than its wheels allow, each restarted node publishing again within
``--rejoin-limit`` s (reported with the time of the new process's first log line), every
robot back within ``--bound`` of its slot within the fault's limit, the bag complete, every
process that was not killed exited cleanly, and (judged with ``--transport udp``, reported on
shared memory) no robot's loop stalled over 0.5 s. Writes
``DIR/chaos.json``; exits 0 only if every check passed.

With ``--containers K`` the run packs its nodes into K containers (the robots and the monitor
apart from the restartable nodes, as ``--respawn on`` packs them) and a kill takes a whole
restartable container: every victim node in it must publish again within the rejoin limit
(``--kill-leader on`` needs the leader robot in a process of its own and is refused).
"""

import argparse
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import yaml

from formation_broadcast import bag_checks
from formation_broadcast.bag_checks import Check
from formation_broadcast.run_tools import NEVER_RESPAWNED, container_count
from formation_broadcast.scenario import LEADER
from formation_broadcast.transport import TRANSPORTS

ROOT_ENV = 'OMNI_FORMATION_ROOT'
#: Reported but not judged on shared memory, where a process SIGKILLed while holding a Fast DDS
#: port stalls every writer pushing into it for 2-3 s (docs/RELIABILITY.md); judged on UDP.
SHM_INFORMATIONAL = ('ticking',)
#: ``... trajectory clock started at 1797510699.243 s (1 s from now) ...``
ORIGIN_LINE = re.compile(r'trajectory clock started at (\d+(?:\.\d*)?) s')
#: Executables the chaos run may kill (the run script restarts them).
VICTIM_EXECUTABLES = ('formation_follower', 'tuner', 'leader_trajectory')


#: A recovery counts once the formation stayed inside the bound this long (s).
HOLD_S = 1.0


def schedule(rng, victims, kills, warmup_s, spacing_s, jitter_s):
    """``[(time_s, node)]``: one kill per slot of ``spacing_s`` after ``warmup_s``, at a
    seeded time in the slot's first ``jitter_s`` seconds, of a seeded victim."""
    return [(warmup_s + k * spacing_s + float(rng.uniform(0.0, jitter_s)),
             str(rng.choice(victims))) for k in range(kills)]


def rejoin_times(node, data):
    """Receive times of the messages that show ``node`` is back: the leader's gains for the
    tuner, the leader's reference for the trajectory, the follower's own reference."""
    if node == 'tuner':
        return data.gains[LEADER].times
    if node == 'leader_trajectory':
        return data.references[LEADER].times
    return data.references[node[:-len('_formation')]].times


def rejoin_time(times, kill_s, gap_s=0.2):
    """Seconds from ``kill_s`` to the first message after the silence that the kill caused."""
    after = np.flatnonzero(times > kill_s)
    for k in after:
        if k > 0 and times[k] - times[k - 1] > gap_s:
            return float(times[k] - kill_s)
    return None


#: The clock time of an rclpy log line: ``[INFO] [1797856425.160945063] [node]: ...``.
LOG_TIME = re.compile(r'^\[[A-Z]+\] \[(\d+\.\d+)\]')


def first_log_after(path, kill_s):
    """Seconds from ``kill_s`` to the first rclpy log line after it in log ``path`` (the
    restarted process's first words), or ``None``."""
    if not os.path.exists(path):
        return None
    with open(path, encoding='utf-8', errors='replace') as stream:
        for line in stream:
            match = LOG_TIME.match(line)
            if match and float(match.group(1)) > kill_s:
                return float(match.group(1)) - kill_s
    return None


def read_table(path):
    """Rows of a tab-separated file (missing file: no rows)."""
    if not os.path.exists(path):
        return []
    with open(path, encoding='utf-8') as stream:
        return [line.rstrip('\n').split('\t') for line in stream if line.strip()]


def wait_for(condition, timeout_s, process):
    """Poll ``condition`` every 0.1 s until true, the run ended, or the timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and process.poll() is None:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def kill_node(out, node):
    """SIGKILL the newest process of ``node``; returns ``(clock time s, pid)``."""
    pid = int([row for row in read_table(os.path.join(out, 'pids.tsv')) if row[0] == node][-1][1])
    os.kill(pid, signal.SIGKILL)
    return time.time(), pid


def members(out):
    """``{process: [(node, executable)]}`` of a run (``members.tsv`` and ``nodes.tsv``)."""
    executables = {row[0]: row[2] for row in read_table(os.path.join(out, 'nodes.tsv'))}
    grouped = {}
    for node, process in read_table(os.path.join(out, 'members.tsv')):
        grouped.setdefault(process, []).append((node, executables[node]))
    return grouped


def victim_processes(out):
    """``{process: [victim nodes in it]}``: one process per victim node, or (containers) each
    container without a node that is never restarted, with the victim nodes inside it."""
    victims = {}
    for process, inside in members(out).items():
        if any(exe in NEVER_RESPAWNED for _, exe in inside):
            continue
        nodes = [node for node, exe in inside if exe in VICTIM_EXECUTABLES]
        if nodes:
            victims[process] = nodes
    return victims


def root():
    """The repository: ``OMNI_FORMATION_ROOT`` (set by the scripts), else the current folder."""
    return os.environ.get(ROOT_ENV) or os.getcwd()


def start_run(args):
    """Start the run script (its own process group) for the chaos run."""
    command = [os.path.join(root(), 'scripts', 'run_formation.sh'), '--scenario', args.scenario,
               '--duration', str(args.duration), '--seed', str(args.seed), '--out', args.out,
               '--respawn', 'on', '--loss', str(args.loss), '--delay', str(args.delay),
               '--jitter', str(args.jitter), '--transport', args.transport]
    if args.containers:
        command += ['--containers', str(args.containers)]
    log = open(os.path.join(args.out, 'run.log'), 'w', encoding='utf-8')
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def clock_started(out):
    """Whether the trajectory clock started (its log says so)."""
    return trajectory_origin(out) is not None


def trajectory_origin(out):
    """Clock time (s) of the trajectory's t = 0 from its log, or None before it started."""
    path = os.path.join(out, 'logs', 'leader_trajectory.log')
    if not os.path.exists(path):
        return None
    with open(path, encoding='utf-8') as stream:
        match = ORIGIN_LINE.search(stream.read())
    return float(match.group(1)) if match else None


def inject(args, process, rng):
    """Kill nodes on the seeded schedule; returns the faults ``[(time_s, node, pid)]``."""
    if not wait_for(lambda: clock_started(args.out), 90.0, process):
        raise RuntimeError(f'the run did not start (see {args.out}/run.log)')
    start = time.monotonic()
    processes = victim_processes(args.out)
    victims = list(processes)  # in start order, as the seeded schedule always drew them
    # Each fault gets its full recovery time (plus the hold) before the next one.
    jitter = args.spacing - args.recovery_limit - HOLD_S
    plan = schedule(rng, victims, args.kills, args.warmup, args.spacing, jitter)
    if args.kill_leader == 'on':
        plan.append((args.warmup + args.kills * args.spacing, LEADER))
    faults = []
    for at_s, node in plan:
        if at_s > args.duration - args.tail:
            break
        wait_for(lambda: time.monotonic() - start >= at_s, at_s + 5.0, process)
        if process.poll() is not None:
            break
        clock_s, pid = kill_node(args.out, processes.get(node, [node])[0])
        inside = '' if processes.get(node, [node]) == [node] else \
            f" ({', '.join(processes[node])})"
        print(f'[chaos] t = {at_s:5.1f} s: killed {node}{inside} (pid {pid})', flush=True)
        faults.append((clock_s, node, pid))
    return faults


def check_exits(out, killed_pids):
    """``exits``: every process not killed by the chaos run exited with status 0."""
    bad = [row for row in read_table(os.path.join(out, 'exits.tsv'))
           if int(row[2]) != 0 and int(row[1]) not in killed_pids]
    killed = [row for row in read_table(os.path.join(out, 'exits.tsv'))
              if int(row[1]) in killed_pids]
    return Check('exits', not bad and len(killed) == len(killed_pids),
                 {'unclean': bad, 'killed_and_reaped': len(killed)})


def robot_limits(out, robots):
    """``{robot: (max body speed, max wheel speed)}`` from the run's robot parameter files."""
    limits = {}
    for robot in robots:
        with open(os.path.join(out, 'params', f'{robot}.yaml'), encoding='utf-8') as stream:
            p = yaml.safe_load(stream)['/**']['ros__parameters']
        wheel = p.get('max_wheel_speed', 30.0)
        radius = p.get('wheel_radius', 0.0508) * p.get('plant_wheel_radius_scale', 1.0)
        limits[robot] = (bag_checks.max_body_speed(radius, p.get('half_length', 0.25), wheel),
                         wheel)
    return limits


def judge(args, faults):
    """Every check of the chaos run."""
    data = bag_checks.load_bag(os.path.join(args.out, 'bag'))
    robots = list(data.truth)
    checks = [bag_checks.check_finite(data.non_finite),
              bag_checks.check_speed(data.truth, data.wheels, robot_limits(args.out, robots))]
    rejoins, ok = [], True
    killed_nodes = victim_processes(args.out)
    for clock_s, process, _ in faults:
        if process == LEADER:
            continue
        started = first_log_after(os.path.join(args.out, 'logs', f'{process}.log'), clock_s)
        for node in killed_nodes.get(process, [process]):
            after = rejoin_time(rejoin_times(node, data), clock_s)
            ok &= after is not None and after <= args.rejoin_limit
            rejoins.append({'node': node, 'rejoined_after_s': after,
                            'first_log_after_s': started})
    checks.append(Check('rejoin', ok, {'limit_s': args.rejoin_limit, 'faults': rejoins}))
    start = data.references[LEADER].times[0] + args.warmup
    end = min(s.times[-1] for r, s in data.truth.items() if r != LEADER)
    grid = np.arange(start, end, 0.05)
    timeline = bag_checks.leader_timeline(data.changes)
    errors = bag_checks.slot_errors(data.truth, data.references,
                                    bag_checks.offsets_of(data.run_info), timeline, grid)
    limits = [(c, n, args.handover_limit if n == LEADER else args.recovery_limit)
              for c, n, _ in faults]
    checks.append(bag_checks.check_recovery(limits, grid, errors, args.bound))
    checks.append(bag_checks.check_complete(data.message_counts, data.metadata_counts,
                                            data.truth, data.published))
    leader_end = {LEADER: c for c, n, _ in faults if n == LEADER}
    checks.append(bag_checks.check_ticking(data.truth, leader_end))
    checks.append(check_exits(args.out, {pid for _, _, pid in faults}))
    return checks, timeline


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='chaos', description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='circle')
    parser.add_argument('--duration', type=float, default=60.0, help='run time (s)')
    parser.add_argument('--seed', type=int, default=1, help='seed of the kills and the relay')
    parser.add_argument('--kills', type=int, default=4, help='restarted-node kills')
    parser.add_argument('--kill-leader', choices=['on', 'off'], default='on',
                        help='kill the leader robot last (handover)')
    parser.add_argument('--warmup', type=float, default=10.0, help='first kill after (s)')
    parser.add_argument('--spacing', type=float, default=8.0, help='one kill per slot (s)')
    parser.add_argument('--tail', type=float, default=10.0,
                        help='no kill in the last TAIL seconds (recovery is judged there)')
    parser.add_argument('--loss', type=float, default=0.0, help='broadcast drop probability')
    parser.add_argument('--delay', type=float, default=0.0, help='broadcast delay (s)')
    parser.add_argument('--jitter', type=float, default=0.0, help='broadcast jitter (s)')
    parser.add_argument('--bound', type=float, default=0.05,
                        help='formation bound after a fault (m)')
    parser.add_argument('--rejoin-limit', type=float, default=3.0,
                        help='a restarted node publishes again within (s)')
    parser.add_argument('--recovery-limit', type=float, default=5.0,
                        help='back within the bound after a restart within (s)')
    parser.add_argument('--handover-limit', type=float, default=8.0,
                        help='back within the bound after the leader died within (s)')
    parser.add_argument('--transport', choices=TRANSPORTS, default='udp',
                        help="the run script's --transport (shm: shared memory)")
    parser.add_argument('--containers', type=container_count, default=0,
                        help="the run script's --containers K (0: a process per node); a kill "
                             'takes a whole restartable container')
    parser.add_argument('--out', required=True, help='run folder')
    args = parser.parse_args(argv)
    if args.containers and args.kill_leader == 'on':
        parser.error('--kill-leader on needs the leader robot in a process of its own: '
                     'use --kill-leader off with --containers')
    if not args.warmup + args.kills * args.spacing <= args.duration - args.tail:
        parser.error(f'{args.kills} kills every {args.spacing:g} s after {args.warmup:g} s do '
                     f'not fit a {args.duration:g} s run with a {args.tail:g} s tail')
    if args.spacing < args.recovery_limit + HOLD_S:
        parser.error(f'--spacing must leave a fault its --recovery-limit plus {HOLD_S:g} s, '
                     f'got {args.spacing:g} s for {args.recovery_limit:g} s')
    if args.tail < args.handover_limit + HOLD_S:
        parser.error(f'--tail must leave the last fault its --handover-limit plus {HOLD_S:g} s, '
                     f'got {args.tail:g} s for {args.handover_limit:g} s')
    return args


def main(argv=None):
    """Command-line entry point; returns 0 if every check passed."""
    args = parse_args(argv)
    if os.path.exists(os.path.join(args.out, 'bag')):
        print(f'chaos: {args.out}/bag exists; choose another --out', file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    process = start_run(args)
    try:
        faults = inject(args, process, np.random.default_rng(args.seed))
        process.wait(timeout=args.duration + 180.0)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)  # SIGINT may be ignored (nohup, CI)
            process.wait(timeout=60.0)
    checks, timeline = judge(args, faults)
    informational = SHM_INFORMATIONAL if args.transport == 'shm' else ()
    judged = {c.name: c.name not in informational for c in checks}
    report = {'settings': vars(args), 'faults': [{'clock_s': c, 'node': n, 'pid': p}
                                                 for c, n, p in faults],
              'leaders': [[t if math.isfinite(t) else None, n] for t, n in timeline],
              'checks': {c.name: {'passed': c.passed, 'judged': judged[c.name], **c.details}
                         for c in checks}}
    with open(os.path.join(args.out, 'chaos.json'), 'w', encoding='utf-8') as stream:
        json.dump(report, stream, indent=2, default=float)
    for c in checks:
        verdict = ('pass' if c.passed else 'FAIL') if judged[c.name] else \
            ('info' if c.passed else 'INFO')
        print(f'[chaos] {c.name:<9} {verdict}  {json.dumps(c.details, default=float)[:300]}')
    passed = all(c.passed for c in checks if judged[c.name])
    print(f'[chaos] {"PASSED" if passed else "FAILED"}; report {args.out}/chaos.json')
    return 0 if passed else 1


if __name__ == '__main__':
    sys.exit(main())
