"""A short chaos run: restarted nodes, a dead leader and a lossy, late broadcast, judged from
the bag by scripts/chaos.sh itself (its exit code and its report)."""

import json
import os
import subprocess

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_short_chaos_run_passes_every_invariant(tmp_path):
    out = str(tmp_path / 'chaos')
    done = subprocess.run(
        [os.path.join(ROOT, 'scripts', 'chaos.sh'), '--duration', '32', '--kills', '2',
         '--warmup', '8', '--spacing', '7', '--tail', '10', '--seed', '3', '--loss', '0.2',
         '--delay', '0.1', '--out', out], capture_output=True, text=True, timeout=300)
    with open(os.path.join(out, 'chaos.json'), encoding='utf-8') as stream:
        report = json.load(stream)
    assert done.returncode == 0, done.stdout + done.stderr
    checks = report['checks']
    assert set(checks) == {'finite', 'speed', 'rejoin', 'recovery', 'complete', 'ticking',
                           'exits'}
    assert all(c['judged'] and c['passed'] for c in checks.values())
    assert [f['node'] for f in report['faults']][-1] == 'leader'
    assert len(report['faults']) == 3
    # The leader died: a successor led for the rest of the run, as the bag's handover says.
    assert report['leaders'][0] == [None, 'leader'] and report['leaders'][-1][1] == 'follower_1'
    for fault in checks['rejoin']['faults']:
        assert fault['rejoined_after_s'] <= 3.0
    assert checks['complete']['counts_match_metadata']
    with open(os.path.join(out, 'logs', 'fault_relay.log'), encoding='utf-8') as stream:
        assert 'drop 0.2, delay 0.1 s' in stream.read()


def test_chaos_run_in_two_containers_kills_the_logic_container(tmp_path):
    """--containers 2: the robots and the monitor apart from the restartable nodes; each kill
    takes the whole logic container, every node in it rejoins, the trajectory keeps its
    clock (the leader's reference moves on by its speed across the gap, no jump)."""
    import numpy as np
    out = str(tmp_path / 'chaos')
    done = subprocess.run(
        [os.path.join(ROOT, 'scripts', 'chaos.sh'), '--duration', '32', '--kills', '2',
         '--warmup', '8', '--spacing', '7', '--tail', '10', '--seed', '3', '--loss', '0.2',
         '--delay', '0.1', '--kill-leader', 'off', '--containers', '2', '--out', out],
        capture_output=True, text=True, timeout=300)
    with open(os.path.join(out, 'chaos.json'), encoding='utf-8') as stream:
        report = json.load(stream)
    assert done.returncode == 0, done.stdout + done.stderr
    assert all(c['judged'] and c['passed'] for c in report['checks'].values())
    assert [f['node'] for f in report['faults']] == ['container_1', 'container_1']
    rejoined = [f['node'] for f in report['checks']['rejoin']['faults']]
    assert rejoined == 2 * ['leader_trajectory', 'follower_1_formation',
                            'follower_2_formation', 'tuner']
    truth = np.load(os.path.join(out, 'ground_truth.npz'))
    t, pose = truth['reference_t'], truth['reference_pose']
    for k in np.flatnonzero(np.diff(t) > 0.2):  # the trajectory's restarts
        jump = np.hypot(*(pose[k + 1, :2] - pose[k, :2]))
        # The circle: radius 1.75 m at 0.35 rad/s, 0.6125 m/s (a chord, within 1 % here).
        assert jump == pytest.approx(0.6125 * (t[k + 1] - t[k]), rel=0.05)


def test_chaos_refuses_to_kill_the_leader_inside_a_container(tmp_path):
    done = subprocess.run(
        [os.path.join(ROOT, 'scripts', 'chaos.sh'), '--containers', '2',
         '--out', str(tmp_path / 'chaos')], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert '--kill-leader on needs the leader robot in a process of its own' in done.stderr
