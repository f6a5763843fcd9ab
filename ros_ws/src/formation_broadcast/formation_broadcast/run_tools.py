"""Helpers of ``scripts/run_formation.sh``: plan a run, summarise its metrics.

``python -m formation_broadcast.run_tools plan --scenario circle --out DIR [--duration S] [--noise on|off] [--tuner on|fixed|off]``
writes ``DIR/params/<node>.yaml`` and ``DIR/nodes.tsv`` (node, package, executable,
params file) and prints the duration; ``... summary DIR/metrics.json`` prints a table.
"""

import argparse
import json
import os
import sys

from formation_broadcast.link_faults import LinkFaultError, LinkFaults
from formation_broadcast.scenario import (LEADER, ScenarioError, load_scenario, node_plan,
                                         write_parameter_file)


def scenario_path(name_or_path):
    """A scenario file path from a path or the name of an installed scenario."""
    if os.path.isfile(name_or_path):
        return name_or_path
    from ament_index_python.packages import get_package_share_directory
    share = get_package_share_directory('formation_broadcast')
    path = os.path.join(share, 'config', 'scenarios', f'{name_or_path}.yaml')
    if not os.path.isfile(path):
        names = sorted(f[:-5] for f in os.listdir(os.path.dirname(path)) if f.endswith('.yaml'))
        raise ScenarioError(f'no scenario {name_or_path!r}: give a file or one of {names}')
    return path


def plan(args):
    """Write parameter files and the node table of a run; print its duration."""
    noise = None if args.noise is None else args.noise == 'on'
    scenario = load_scenario(scenario_path(args.scenario), noise=noise, duration=args.duration)
    params_dir = os.path.join(args.out, 'params')
    os.makedirs(params_dir, exist_ok=True)
    rows = []
    faults = LinkFaults(args.loss, args.delay, args.jitter, args.reorder == 'on')
    for spec in node_plan(scenario, args.out, seed=args.seed, tuner=args.tuner,
                          artifact=args.artifact, record=args.record == 'on', faults=faults,
                          handover=args.handover == 'on', base=args.base):
        path = os.path.join(params_dir, f'{spec.node_name}.yaml')
        write_parameter_file(spec, path)
        rows.append('\t'.join([spec.node_name, spec.package, spec.executable, path]))
    with open(os.path.join(args.out, 'nodes.tsv'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(rows) + '\n')
    print(f'{scenario.duration_s:g}')


def pack(args):
    """Write ``DIR/processes.tsv``, the processes the run script starts: the node table as is,
    or (``--containers K``) the recorder alone and the other nodes spread over K containers
    (``DIR/containers/container_<i>.tsv``, balanced by cost: :func:`balanced`), plus
    ``DIR/members.tsv`` (node, the process that runs it)."""
    with open(os.path.join(args.out, 'nodes.tsv'), encoding='utf-8') as stream:
        rows = [line.rstrip('\n').split('\t') for line in stream if line.strip()]
    processes, members = pack_rows(rows, args.containers, os.path.join(args.out, 'containers'),
                                   apart=args.respawn == 'on')
    for name, lines in (('processes.tsv', processes), ('members.tsv', members)):
        with open(os.path.join(args.out, name), 'w', encoding='utf-8') as stream:
            stream.write(''.join('\t'.join(line) + '\n' for line in lines))


#: Executables never restarted (``--respawn on`` restarts the others): a simulated robot
#: would start again at its initial pose, an observer without what it had measured.
NEVER_RESPAWNED = ('robot', 'base_sim', 'formation_monitor', 'recorder')


def pack_rows(rows, containers, folder, apart=False):
    """``(processes, members)`` rows of :func:`pack`; writes the container tables.

    With ``apart`` (``--respawn on``) and two or more containers, the nodes that are never
    restarted (:data:`NEVER_RESPAWNED`) fill the first ``ceil(K / 2)`` containers and the
    restartable ones the others, so that restarting a container restarts no robot."""
    if containers == 0:
        return rows, [(row[0], row[0]) for row in rows]
    alone = [row for row in rows if row[2] == 'recorder']
    packed = [row for row in rows if row[2] != 'recorder']
    if containers > len(packed):
        raise ValueError(f'--containers {containers} is more than the {len(packed)} nodes to '
                         'pack')
    groups = [packed]
    if apart and containers >= 2:
        kept = [row for row in packed if row[2] in NEVER_RESPAWNED]
        groups = [kept, [row for row in packed if row[2] not in NEVER_RESPAWNED]]
    counts = [containers] if len(groups) == 1 else [(containers + 1) // 2, containers // 2]
    robots = sum(row[2] == 'robot' for row in rows) or 1  # one robot node per robot
    os.makedirs(folder, exist_ok=True)
    processes, members = list(alone), [(row[0], row[0]) for row in alone]
    index = 0
    for group, count in zip(groups, counts):
        for inside in balanced(group, count, robots):
            index = _write_container(folder, index, leader_robot_last(inside), processes,
                                     members)
    return processes, members


def leader_robot_last(rows):
    """``rows`` in start order, but the leader's robot after every other robot.

    A container's simulated robots tick from one timer in the order they were built
    (:mod:`omni_robot.tick_group`), and what the first ones publish is taken only after the
    last one's tick. Every follower waits for the leader's broadcast: built last, the leader
    ticks last, and its broadcast is not held up by the other robots' ticks (at 3 robots in
    one container the hop from it to the followers' references was 1.2-1.9 times the one across
    processes with the leader ticking first, 2026-12-17). Since 2026-12-21 the group reads one
    clock a tick and the scenario's leader ticks after the group's batch, with its own clock
    reading (the robot's ``tick_last``); this order still serves a leader robot without it."""
    leader = [row for row in rows if row[0] == LEADER and row[2] == 'robot']
    others = [row for row in rows if row not in leader]
    robots = [i for i, row in enumerate(others) if row[2] == 'robot']
    if not leader or not robots:
        return rows
    return others[:robots[-1] + 1] + leader + others[robots[-1] + 1:]


#: CPU of a node by executable, relative to a robot's, and how it grows with the formation:
#: ``(fixed, per robot)``. From the callbacks' thread CPU time at 25 robots in two containers
#: with the robots of a container stepped as one batch (`scripts/bench/callback_cpu.py`,
#: per period, in the container that kept its rate): a robot 620 us (its share of the batched tick, its reference and gains
#: messages), a follower's logic 530 (the broadcasts through the shared hub, its timer), the
#: tuner 640 per robot (its tick 10.3 ms, every robot's reference and command), the monitor
#: 100 per robot, the trajectory 240. (The costs with the robots stepped one by one, follower
#: 0.48, tuner 0.41 per robot, monitor 0.10, trajectory 0.29, put the tuner's container at
#: about 58 % of the load with the batch, which ran its timers at 15 Hz.)
NODE_COST = {'robot': (1.0, 0.0), 'base_sim': (0.7, 0.0), 'formation_follower': (0.85, 0.0),
             'tuner': (0.0, 1.03), 'formation_monitor': (0.0, 0.165),
             'leader_trajectory': (0.39, 0.0)}


def balanced(rows, count, robots):
    """``rows`` split into ``count`` lists of about equal cost (:data:`NODE_COST`, in a
    formation of ``robots``): the costliest node first to the cheapest container so far; each
    list keeps the start order. Round robin by count put the tuner (a quarter of a robot per
    robot) on top of half the robots: 24 % missed ticks in its container against 7 %."""
    def cost(row):
        fixed, per_robot = NODE_COST.get(row[2], (1.0, 0.0))
        return fixed + per_robot * robots
    loads, assigned = [0.0] * count, {}
    for position in sorted(range(len(rows)), key=lambda i: -cost(rows[i])):
        target = loads.index(min(loads))
        loads[target] += cost(rows[position])
        assigned[position] = target
    return [[row for i, row in enumerate(rows) if assigned[i] == k] for k in range(count)]


def _write_container(folder, index, inside, processes, members):
    """Write ``container_<index>``'s table of the rows ``inside``; returns the next index."""
    if inside:
        name = f'container_{index}'
        table = os.path.join(folder, f'{name}.tsv')
        with open(table, 'w', encoding='utf-8') as stream:
            stream.write(''.join('\t'.join(row) + '\n' for row in inside))
        processes.append([name, 'omni_robot', 'container', table])
        members.extend((row[0], name) for row in inside)
        index += 1
    return index


def container_count(text):
    """``--containers``: a whole number >= 0 (0: one process per node)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'--containers must be a whole number >= 0, got '
                                         f'{text!r}') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'--containers must be >= 0, got {value}')
    return value


def probability(text):
    """argparse type: a number in [0, 1]."""
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f'must be a probability in [0, 1], got {text}')
    return value


def seconds(text):
    """argparse type: a finite number of seconds >= 0."""
    value = float(text)
    if not (value >= 0.0 and value < float('inf')):
        raise argparse.ArgumentTypeError(f'must be a finite number of seconds >= 0, got {text}')
    return value


def _fmt(value, unit='', scale=1.0):
    return 'never' if value is None else f'{value * scale:.3g}{unit}'


def summary(args):
    """Print the metrics file as a short table."""
    with open(args.metrics, encoding='utf-8') as stream:
        metrics = json.load(stream)
    print(f"scenario {metrics['scenario']}, {metrics['duration_s']:.1f} s, "
          f"noise {'on' if metrics['noise'] else 'off'}")
    print(f"{'robot':<12} {'settling':>9} {'rms error':>10} {'max error':>10} {'missed ticks':>13}")
    rows = [('leader', metrics['leader']['settling_time_s'], metrics['leader']['rms_error_m'],
             metrics['leader']['max_error_m'])]
    rows += [(name, f['settling_time_s'], f['rms_formation_error_m'], f['max_formation_error_m'])
             for name, f in metrics['followers'].items()]
    for name, settle, rms, peak in rows:
        ticks = metrics['ticks'].get(name, {'expected': 0, 'missed': 0})
        print(f"{name:<12} {_fmt(settle, ' s'):>9} {_fmt(rms, ' mm', 1e3):>10} "
              f"{_fmt(peak, ' mm', 1e3):>10} {ticks['missed']:>6}/{ticks['expected']}")


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='run_tools', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    p = sub.add_parser('plan', help='write the parameter files and node table of a run')
    p.add_argument('--scenario', required=True, help='scenario name or YAML file')
    p.add_argument('--out', required=True, help='run folder')
    p.add_argument('--duration', type=float, help='override the scenario duration (s)')
    p.add_argument('--noise', choices=['on', 'off'], help="override the scenario's noise")
    p.add_argument('--seed', type=int, default=0, help='base noise seed')
    p.add_argument('--tuner', choices=['on', 'fixed', 'off'], default='on',
                   help='gain tuner: adaptive, fixed artifact gains, or none')
    p.add_argument('--artifact', default='', help='tuner artifact (default: the shipped one)')
    p.add_argument('--record', choices=['on', 'off'], default='on',
                   help='record every topic into DIR/bag')
    p.add_argument('--loss', type=probability, default=0.0,
                   help='broadcast drop probability (a fault relay is started)')
    p.add_argument('--delay', type=seconds, default=0.0, help='broadcast delay (s)')
    p.add_argument('--jitter', type=seconds, default=0.0, help='extra broadcast delay U(0, J) (s)')
    p.add_argument('--reorder', choices=['on', 'off'], default='off',
                   help='let the jitter reorder broadcasts')
    p.add_argument('--base', choices=['sim', 'external'], default='sim',
                   help='external: each robot drives a base_sim node by cmd_vel/odom')
    p.add_argument('--handover', choices=['on', 'off'], default='on',
                   help="use the scenario's leader handover section")
    p.set_defaults(handler=plan)
    k = sub.add_parser('pack', help='the processes of a planned run (containers or not)')
    k.add_argument('--out', required=True, help='run folder (with nodes.tsv)')
    k.add_argument('--containers', type=container_count, default=0,
                   help='K containers for every node but the recorder (0: a process each)')
    k.add_argument('--respawn', choices=['on', 'off'], default='off',
                   help='on: the robots and observers apart from the restartable nodes')
    k.set_defaults(handler=pack)
    s = sub.add_parser('summary', help='print a metrics.json as a table')
    s.add_argument('metrics')
    s.set_defaults(handler=summary)
    args = parser.parse_args(argv)
    try:
        args.handler(args)
    except (ScenarioError, LinkFaultError, OSError, ValueError) as error:
        print(f'run_tools: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
