"""The shared main(): a hung rclpy teardown is bounded by the watchdog and said in the log."""

import signal
import subprocess
import sys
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


def test_hung_teardown_ends_after_the_limit_with_the_nodes_exit_code():
    process = subprocess.Popen([sys.executable, '-c', HUNG_NODE], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline().strip() == 'spinning'
        process.send_signal(signal.SIGINT)
        stopped = time.monotonic()
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0
    assert 4.5 < time.monotonic() - stopped < 15.0
    assert 'outputs saved' in out
    assert 'hangs: teardown hung for 5 s in rclpy' in err and 'destroy_node' in err
