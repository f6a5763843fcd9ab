"""The restart's spare (omni_robot.standby): imported ahead, runs its node only on SIGUSR2."""

import os
import signal
import subprocess
import sys

import yaml

from omni_robot.standby import find_entry_point, main

CIRCLE = os.path.join(os.path.dirname(__file__), '..', '..', 'formation_broadcast', 'config',
                      'scenarios', 'circle.yaml')
TRAJECTORY_PARAMETERS = {'scenario_file': os.path.abspath(CIRCLE), 'robot': 'leader'}


def start_spare(tmp_path, *node_arguments):
    params = tmp_path / 'trajectory.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': TRAJECTORY_PARAMETERS}}))
    return subprocess.Popen(
        [sys.executable, '-m', 'omni_robot.standby', 'formation_broadcast', 'leader_trajectory',
         '--ros-args', '-r', '__node:=spare_trajectory', '--params-file', str(params),
         *node_arguments],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED='1'))


def read_until(process, text):
    """Lines of ``process`` up to the first holding ``text`` (fails at its end)."""
    seen = ''
    while text not in seen:
        line = process.stdout.readline()
        assert line, seen
        seen += line
    return seen


def test_entry_points_are_found_by_package_and_executable():
    entry = find_entry_point('formation_broadcast', 'leader_trajectory')
    assert entry.value == 'formation_broadcast.leader_trajectory_node:main'
    assert find_entry_point('omni_robot', 'leader_trajectory') is None


def test_an_unknown_executable_or_no_arguments_are_refused(capsys):
    assert main(['omni_robot', 'teleport']) == 2
    assert "standby: no executable 'teleport' in package 'omni_robot'" in capsys.readouterr().err
    assert main(['omni_robot']) == 2
    assert 'usage: standby PACKAGE EXECUTABLE [ARGUMENTS...]' in capsys.readouterr().err
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGUSR2, signal.SIGINT, signal.SIGTERM})


def test_a_spare_stopped_before_its_signal_runs_nothing(tmp_path):
    process = start_spare(tmp_path)
    try:
        ready = read_until(process, 'standby ready')
        assert f'standby ready (pid {process.pid}): formation_broadcast leader_trajectory' \
            in ready
        process.send_signal(signal.SIGTERM)
        out, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0
    assert 'publishing' not in out


def test_a_spare_runs_its_node_with_its_arguments_on_sigusr2(tmp_path):
    process = start_spare(tmp_path, '-p', 'rate_hz:=20.0')
    try:
        read_until(process, 'standby ready')
        process.send_signal(signal.SIGUSR2)
        started = read_until(process, 'publishing')
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0
    assert '[spare_trajectory]: publishing circle trajectory on /leader/reference at 20 Hz' \
        in started
