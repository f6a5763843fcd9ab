"""`ros2 run` after `source scripts/env.sh` on the wheels install (no ros2cli)."""

import os
import shutil
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

pytestmark = pytest.mark.skipif(shutil.which('ros2') is not None,
                                reason='a real ros2 is installed and used untouched')


def in_env(command):
    return subprocess.run(['bash', '-c', f'source scripts/env.sh && {command}'], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_ros2_run_resolves_the_executable_through_the_ament_index():
    done = in_env('ros2 run omni_robot robot --help')
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith('usage: robot [--ros-args')
    assert 'rate_hz (default 50.0' in done.stdout


@pytest.mark.parametrize('command, code, says', [
    ('ros2 run nope robot', 1, "Package 'nope' not found"),
    ('ros2 run omni_robot nope', 1, 'No executable found: nope in package omni_robot'),
    ('ros2 bag record -a', 2, 'ros2 run formation_broadcast recorder'),
    ('ros2 bag play BAG', 2, 'ros2 run formation_broadcast replayer'),
    ('ros2 topic list', 2, 'ros2 topic: needs a full ROS 2 install'),
])
def test_other_verbs_say_what_to_use(command, code, says):
    done = in_env(command)
    assert done.returncode == code
    assert says in done.stderr
