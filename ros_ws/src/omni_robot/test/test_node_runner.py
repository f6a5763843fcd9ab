"""The shared main(): exit codes, help, and a teardown that cannot hang the exit."""

import signal
import subprocess
import sys
import threading
import time

import pytest

pytestmark = pytest.mark.ros

HUNG_NODE = '''
import sys, time
from rclpy.node import Node
from omni_robot.node_runner import run_node

class Hangs(Node):
    def __init__(self):
        super().__init__('hangs')
        self.create_timer(0.05, lambda: print('spinning', flush=True))
    def on_shutdown(self):
        print('outputs saved', flush=True)
    def destroy_node(self):
        time.sleep(120)  # stands for rclpy's destroy_when_not_in_use() never returning

sys.exit(run_node(Hangs, 'hangs'))
'''


def interrupt_when_spinning(script):
    """Run ``script``, SIGINT it once it spins; ``(exit code, stdout, stderr, seconds from the
    signal to the exit)``."""
    process = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline().strip() == 'spinning'
        process.send_signal(signal.SIGINT)
        stopped = time.monotonic()
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    return process.returncode, out, err, time.monotonic() - stopped


def test_the_nodes_are_not_destroyed_so_a_hanging_destroy_cannot_stop_the_exit():
    code, out, err, elapsed = interrupt_when_spinning(HUNG_NODE)
    assert code == 0, err
    assert elapsed < 4.5  # before the watchdog's limit: nothing waited
    assert 'outputs saved' in out and 'teardown hung' not in err


SATURATED_NODES = '''
import time
from rclpy.node import Node
from omni_robot.node_runner import run_nodes

class Busy(Node):
    """A 2 ms timer whose callback takes 3 ms: the executor never runs out of work."""
    def __init__(self, name):
        super().__init__(name)
        self.calls = 0
        self.create_timer(0.002, self.work)
    def work(self):
        self.calls += 1
        if self.calls == 5 and self.get_name() == 'busy_0':
            print('spinning', flush=True)
        end = time.perf_counter() + 0.003
        while time.perf_counter() < end:
            pass

run_nodes([lambda: Busy('busy_0'), lambda: Busy('busy_1')], 'busy')
'''


def test_a_saturated_executor_still_stops_on_sigint():
    # The events executor's timeout does not end its spin while callbacks wait: without the
    # runner's own timer this process ran on for more than 20 s after SIGINT.
    code, _, err, elapsed = interrupt_when_spinning(SATURATED_NODES)
    assert code == 0, err
    assert elapsed < 2.0


GIL_HUNG_NODE = HUNG_NODE.replace('import sys, time', """import ctypes, sys, time
import rclpy
# Stands for rclpy's teardown blocking in C++ without releasing the GIL.
rclpy.try_shutdown = lambda: ctypes.PyDLL(None).sleep(120)""")


def test_a_teardown_hung_holding_the_gil_is_ended_by_the_c_backstop():
    code, out, err, elapsed = interrupt_when_spinning(GIL_HUNG_NODE)
    # The Python watchdog (5 s) cannot run; faulthandler's (7 s) exits 1 with the tracebacks.
    assert code == 1
    assert 6.5 < elapsed < 15.0
    assert 'outputs saved' in out
    assert 'Timeout (0:00:07)!' in err and '_teardown' in err


STUCK_NODE = '''
import sys, time
from rclpy.node import Node
from omni_robot.node_runner import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck')
        self.create_timer(0.05, self.callback_that_never_returns)
    def callback_that_never_returns(self):
        print('stuck', flush=True)
        time.sleep(120)  # stands for a spin that never comes back to check the stop flag

sys.exit(run_node(Stuck, 'stuck'))
'''


def test_sigusr1_makes_a_stuck_node_say_where_it_is():
    # run_formation.sh sends it to a node that ignored SIGINT for 10 s, before SIGKILL.
    process = subprocess.Popen([sys.executable, '-c', STUCK_NODE], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    bound = threading.Timer(30.0, process.kill)  # ends the reads below if nothing comes
    bound.start()
    try:
        assert process.stdout.readline().strip() == 'stuck'
        process.send_signal(signal.SIGINT)  # only sets the flag: the callback never returns
        process.send_signal(signal.SIGUSR1)
        lines = []
        while not any('callback_that_never_returns' in line for line in lines):
            line = process.stderr.readline()
            if not line:
                break
            lines.append(line)
    finally:
        bound.cancel()
        process.kill()
        process.communicate(timeout=30)
    err = ''.join(lines)
    # The kernel hands a process-directed signal to any thread that does not block it (a DDS
    # thread too): the stuck one is then "Thread 0x..." rather than "Current thread 0x...".
    assert 'thread 0x' in err.lower() and '(most recent call first)' in err
    assert 'in callback_that_never_returns' in err


def test_executor_defaults_to_events_and_a_node_may_insist_on_single(monkeypatch):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from omni_robot.node_runner import make_executor
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        monkeypatch.delenv('OMNI_EXECUTOR', raising=False)
        # rclpy.experimental.EventsExecutor is a factory of a pybind11 class of that name.
        assert type(make_executor(context=context)).__name__ == 'EventsExecutor'
        monkeypatch.setenv('OMNI_EXECUTOR', 'single')
        assert isinstance(make_executor(context=context), SingleThreadedExecutor)
        monkeypatch.setenv('OMNI_EXECUTOR', 'events')
        assert isinstance(make_executor('single', context), SingleThreadedExecutor)
        monkeypatch.setenv('OMNI_EXECUTOR', 'multi')
        with pytest.raises(ValueError,
                           match="OMNI_EXECUTOR must be 'single' or 'events', got 'multi'"):
            make_executor(context=context)
    finally:
        rclpy.try_shutdown(context=context)


def test_help_lists_the_parameters_and_starts_nothing(capsys):
    from omni_robot.node_runner import run_node
    from omni_robot.ros_params import ParamSpec

    def never():
        raise AssertionError('--help must not create the node')
    specs = [ParamSpec('rate', 50.0, 'Control rate (Hz)', (1.0, 500.0)),
             ParamSpec('name', 'robot', 'Robot name', read_only=True)]
    assert run_node(never, 'demo', ['demo', '--help'], parameters=specs,
                    summary='A demo node.') == 0
    assert capsys.readouterr().out.splitlines() == [
        'usage: demo [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] [-r __node:=NAME]]',
        '', 'A demo node.', '', 'parameters:',
        "  rate (default 50.0, range 1 to 500)", '      Control rate (Hz)',
        "  name (default 'robot', read-only)", '      Robot name']


def test_help_after_ros_args_is_not_ours():
    from omni_robot.node_runner import wants_help
    assert wants_help(['robot', '-h']) and wants_help(['robot', '--help', '--ros-args'])
    assert not wants_help(['robot', '--ros-args', '--help'])  # rcl's own arguments


def test_the_robot_executable_answers_help():
    done = subprocess.run([sys.executable, '-m', 'omni_robot.robot_node', '--help'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert 'max_wheel_speed (default 30.0' in done.stdout


EXIT_NODE = '''
import re, sys
import yaml
from rclpy.node import Node
from omni_robot.node_runner import run_node

class Node_(Node):
    def __init__(self):
        super().__init__('exits')
        FAILURE = '{failure}'
        if FAILURE == 'regex':
            re.compile('(')
        if FAILURE == 'yaml':
            yaml.safe_load('a: [')
        if FAILURE == 'value':
            raise ValueError('rate must be > 0, got -1')
        self.create_timer(0.01, self.tick)
    def tick(self):
        if '{failure}' == 'runtime':
            raise ValueError('a bug while running')
        if '{failure}' == 'shutdown':
            raise KeyboardInterrupt
    def on_shutdown(self):
        print('saving', flush=True)
        if '{failure}' == 'shutdown':
            raise RuntimeError('could not save')

sys.exit(run_node(Node_, 'exits'))
'''


@pytest.mark.parametrize('failure, code, says', [
    ('value', 2, 'exits: invalid configuration: rate must be > 0, got -1'),
    ('regex', 2, 'exits: invalid configuration: error: missing ), unterminated subpattern'),
    ('yaml', 2, 'exits: invalid configuration: ParserError: '),
    ('runtime', 1, 'exits: failed while running (traceback above)'),
    ('shutdown', 1, 'exits: on_shutdown failed (traceback above)'),
])
def test_exit_codes_say_configuration_or_failure(failure, code, says):
    done = subprocess.run([sys.executable, '-c', EXIT_NODE.replace('{failure}', failure)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == code
    assert says in done.stderr
    assert ('Traceback' in done.stderr) == (code == 1)
    if failure in ('runtime', 'shutdown'):
        assert 'saving' in done.stdout  # teardown ran
