"""Fuzz runs: a live formation under bad and forged messages on every input topic, judged
from the bag by scripts/fuzz.sh itself (its exit code and its report)."""

import json
import os
import subprocess

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def fuzz(out, *options):
    done = subprocess.run(
        [os.path.join(ROOT, 'scripts', 'fuzz.sh'), '--duration', '22', '--warmup', '6',
         '--fuzz-seconds', '6', '--seed', '2', '--out', out, *options],
        capture_output=True, text=True, timeout=300)
    with open(os.path.join(out, 'fuzz.json'), encoding='utf-8') as stream:
        return done, json.load(stream)['checks']


def test_garbage_on_every_input_moves_no_robot(tmp_path):
    done, checks = fuzz(str(tmp_path / 'fuzz'))
    assert done.returncode == 0, done.stdout + done.stderr
    assert set(checks) == {'finite', 'speed', 'deviation', 'rate', 'report', 'exits'}
    assert all(c['passed'] for c in checks.values())
    for robot, worst in checks['deviation']['during_fuzz_max_m'].items():
        assert worst < 0.05, robot
    assert checks['rate']['messages_per_s'] >= 150.0
    assert checks['exits']['run_status'] == 0
    skipped = checks['report']['by_topic']
    assert skipped['/leader/reference']['out_of_range'] > 0
    assert skipped['/leader/reference']['implausible_jump'] > 0


def test_forged_stream_does_not_hide_a_dead_leader(tmp_path):
    done, checks = fuzz(str(tmp_path / 'fuzz'), '--kill-leader', 'on')
    assert done.returncode == 0, done.stdout + done.stderr
    assert set(checks) == {'finite', 'speed', 'hold', 'rate', 'report', 'exits'}
    holds = checks['hold']['after_last_broadcast_s']
    assert set(holds) == {'follower_1', 'follower_2'}
    assert all(0.35 <= h <= 0.5 for h in holds.values())  # leader_timeout 0.35 s
