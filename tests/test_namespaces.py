"""Two formations in one ROS domain, each under its own namespace, do not hear each other."""

import json
import os
import subprocess

import pytest

from formation_broadcast.bag import read_channels

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_two_formations_side_by_side(tmp_path):
    runs = {}
    for name, scenario in (('team_a', 'circle'), ('team_b', 'daisy')):
        out = str(tmp_path / name)
        runs[name] = (out, subprocess.Popen(
            [os.path.join(ROOT, 'scripts', 'run_formation.sh'), '--namespace', name,
             '--scenario', scenario, '--duration', '12', '--tuner', 'off', '--out', out],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    for name, (out, process) in runs.items():
        log, _ = process.communicate(timeout=240)
        assert process.returncode == 0, log
        topics = read_channels(os.path.join(out, 'bag'))
        assert f'/{name}/formation/odom' in topics and f'/{name}/diagnostics' in topics
        assert f'/{name}/formation/markers' in topics
        assert all(t.startswith(f'/{name}/') for t in topics), sorted(topics)
        with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
            metrics = json.load(stream)
        # Had they heard each other, every follower would chase two leaders named 'leader'
        # (one on the circle, one on the daisy) and nobody would be in its slot.
        assert metrics['leader']['rms_error_m'] < 0.01
        for follower in metrics['followers'].values():
            assert follower['rms_formation_error_m'] < 0.02
