"""Several of the project's nodes in one process, on one executor.

    ros2 run omni_robot container --table FILE [--ros-args -r __ns:=/NAME ...]

The node table is a TSV file, one node per line: ``NODE_NAME  PACKAGE  EXECUTABLE
PARAMS_FILE`` (the run script's ``nodes.tsv`` format; ``PARAMS_FILE`` is a ``--params-file``
YAML with a ``/**`` section). Each node is built from the class of its executable
(:data:`NODE_CLASSES`) with its own name and parameters, so it keeps its topics, parameters and
diagnostics; all of them spin on one executor, the nodes that read the broadcast share one
subscription of it (:mod:`omni_robot.broadcast_hub`), which also reads the container's robots'
broadcasts in process, and the simulated robots of one rate share one timer
(:mod:`omni_robot.tick_group`). A callback that raises is printed
and counted and the other nodes go on; SIGINT/SIGTERM stop them all (each one's outputs
saved, as a single node's are). Exit codes as for every node: 2 for a table or a node
configuration refused (naming it), 1 for a failure while stopping.
"""

import argparse
import importlib
import os
import sys

import yaml
from rclpy.parameter import Parameter

from omni_robot.node_runner import run_nodes
from omni_robot.sharing import share_in_container

#: ``PACKAGE/EXECUTABLE`` -> ``module:Class`` of every node a container can hold.
NODE_CLASSES = {
    'omni_robot/robot': 'omni_robot.robot_node:RobotNode',
    'omni_robot/base_sim': 'omni_robot.base_sim_node:BaseSimNode',
    'formation_broadcast/leader_trajectory':
        'formation_broadcast.leader_trajectory_node:LeaderTrajectoryNode',
    'formation_broadcast/formation_follower': 'formation_broadcast.follower_node:FollowerNode',
    'formation_broadcast/formation_monitor': 'formation_broadcast.monitor_node:MonitorNode',
    'formation_broadcast/fault_relay': 'formation_broadcast.fault_relay_node:FaultRelayNode',
    'formation_broadcast/recorder': 'formation_broadcast.recorder_node:RecorderNode',
    'gakf_tuner/tuner': 'gakf_tuner.tuner_node:TunerNode',
}


class TableError(ValueError):
    """Raised for a node table the container cannot run, naming the line."""


def read_table(path):
    """``[(node_name, 'module:Class', params_file)]`` of a node table; refuses an unknown
    executable, a malformed line, a missing parameter file or an empty table."""
    try:
        with open(path, encoding='utf-8') as stream:
            lines = [line.rstrip('\n') for line in stream if line.strip()]
    except OSError as error:
        raise TableError(f'{path}: cannot read the node table ({error.strerror})') from None
    entries = []
    for number, line in enumerate(lines, start=1):
        fields = line.split('\t')
        if len(fields) != 4:
            raise TableError(f'{path}:{number}: expected NODE PACKAGE EXECUTABLE PARAMS_FILE '
                             f'separated by tabs, got {line!r}')
        node, package, executable, params = fields
        key = f'{package}/{executable}'
        if key not in NODE_CLASSES:
            raise TableError(f'{path}:{number}: unknown node class {key!r} (known: '
                             f"{', '.join(sorted(NODE_CLASSES))})")
        if not os.path.isfile(params):
            raise TableError(f'{path}:{number}: parameter file {params!r} not found')
        entries.append((node, NODE_CLASSES[key], params))
    if not entries:
        raise TableError(f'{path}: the node table is empty')
    return entries


def parameters_from_file(path):
    """The ``/**`` parameters of a ``--params-file`` YAML as rclpy Parameters."""
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream) or {}
    values = (data.get('/**') or {}).get('ros__parameters') or {}
    return [Parameter(name, value=value) for name, value in values.items()]


def node_factory(node_name, class_path, params_file):
    """A factory building one node of the table (called once rclpy is initialised)."""
    def build():
        module, _, cls = class_path.partition(':')
        node_class = getattr(importlib.import_module(module), cls)
        return node_class(node_name=node_name,
                          parameter_overrides=parameters_from_file(params_file))
    return build


def parse_options(argv):
    """The container's own options: the arguments of ``argv`` before ``--ros-args``."""
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    parser = argparse.ArgumentParser(prog='container', description=__doc__.split('\n')[0])
    parser.add_argument('--table', required=True, help='node table (TSV, see the module doc)')
    return parser.parse_args(own)


def preload(argv):
    """Import the node classes of the table that ``argv`` names, ahead of the start
    (:mod:`omni_robot.standby`); a table it cannot read is left for :func:`main` to refuse."""
    try:
        entries = read_table(parse_options(argv).table)
    except (TableError, SystemExit):
        return
    for _, class_path, _ in entries:
        importlib.import_module(class_path.partition(':')[0])


def main(args=None):
    """Entry point of ``ros2 run omni_robot container``."""
    argv = sys.argv if args is None else args
    options = parse_options(argv)
    try:
        entries = read_table(options.table)
    except TableError as error:
        print(f'container: invalid configuration: {error}', file=sys.stderr)
        return 2
    share_in_container()
    return run_nodes([node_factory(*entry) for entry in entries], 'container', argv,
                     keep_going=True)


if __name__ == '__main__':
    sys.exit(main())
