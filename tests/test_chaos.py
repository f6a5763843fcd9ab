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
