"""The container: several nodes in one process, one failing node does not stop the others."""

import os
import signal
import subprocess
import sys

import pytest
import yaml

pytestmark = pytest.mark.ros

RAISER_AND_COUNTER = '''
import sys
from rclpy.node import Node
from omni_robot.node_runner import run_nodes

class Raiser(Node):
    def __init__(self):
        super().__init__('raiser')
        self.create_timer(0.02, self.tick)
    def tick(self):
        raise RuntimeError('a bug in one node')

class Counter(Node):
    def __init__(self):
        super().__init__('counter')
        self.ticks = 0
        self.finished = False
        self.create_timer(0.02, self.tick)
    def tick(self):
        self.ticks += 1
        self.finished = self.ticks >= 25
    def on_shutdown(self):
        print(f'counter saved {self.ticks} ticks', flush=True)

sys.exit(run_nodes([Raiser, Counter], 'demo', keep_going=True))
'''


def test_a_raising_node_is_counted_and_the_others_go_on():
    done = subprocess.run([sys.executable, '-c', RAISER_AND_COUNTER], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert 'counter saved 25 ticks' in done.stdout
    assert 'RuntimeError: a bug in one node' in done.stderr
    assert 'demo: a callback raised (1 so far, traceback above); the other nodes go on' \
        in done.stderr
    # 25 failures: five in full, none of the per-hundred lines yet.
    assert done.stderr.count('RuntimeError: a bug in one node') == 5
    assert 'callbacks raised so far' not in done.stderr


def write_table(tmp_path, rows):
    lines = []
    for node, package, executable, parameters in rows:
        params = tmp_path / f'{node}.yaml'
        params.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
        lines.append('\t'.join([node, package, executable, str(params)]))
    table = tmp_path / 'table.tsv'
    table.write_text('\n'.join(lines) + '\n')
    return table


def test_sigterm_stops_every_node_of_a_container(tmp_path):
    table = write_table(tmp_path, [
        ('r1', 'omni_robot', 'robot', {'name': 'r1', 'initial_pose': [0.0, 0.0, 0.0]}),
        ('r1_base', 'omni_robot', 'base_sim', {'name': 'r2'}),
    ])
    process = subprocess.Popen([sys.executable, '-m', 'omni_robot.container', '--table',
                                str(table)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    try:
        seen = ''
        while 'braking until a command' not in seen or "robot 'r1'" not in seen:
            line = process.stderr.readline()
            assert line, seen
            seen += line
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    # Both nodes saved their outputs (their shutdown lines) before the process ended.
    assert '[r1]: published' in err and '[r1_base]: ' in err and 'with a late command' in err


def test_a_bad_table_is_refused_naming_the_line(tmp_path):
    table = write_table(tmp_path, [('x', 'omni_robot', 'teleport', {})])
    done = subprocess.run([sys.executable, '-m', 'omni_robot.container', '--table', str(table)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "table.tsv:1: unknown node class 'omni_robot/teleport'" in done.stderr
    empty = tmp_path / 'empty.tsv'
    empty.write_text('')
    done = subprocess.run([sys.executable, '-m', 'omni_robot.container', '--table', str(empty)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and 'the node table is empty' in done.stderr
    bad = write_table(tmp_path, [('r1', 'omni_robot', 'robot', {'base': 'wheels'})])
    done = subprocess.run([sys.executable, '-m', 'omni_robot.container', '--table', str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "container: invalid configuration: parameter 'base' must be one of sim, external" \
        in done.stderr


def test_preload_imports_the_node_classes_of_the_table(tmp_path):
    """A restart's spare of a container (omni_robot.standby) imports its nodes ahead."""
    table = write_table(tmp_path, [('tuner', 'gakf_tuner', 'tuner', {})])
    script = ('import sys; from omni_robot.container import preload; '
              'before = "gakf_tuner.tuner_node" in sys.modules; '
              f'preload(["container", "--table", {str(table)!r}, "--ros-args"]); '
              'print(before, "gakf_tuner.tuner_node" in sys.modules)')
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          timeout=60)
    assert done.stdout.split() == ['False', 'True'], done.stderr
