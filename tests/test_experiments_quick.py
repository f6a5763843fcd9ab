"""scripts/experiments.sh --quick: the studies run end to end and their numbers hang together."""

import json
import os
import subprocess

import pytest

pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope='module')
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp('results')
    done = subprocess.run([os.path.join(ROOT, 'scripts', 'experiments.sh'), '--quick',
                           '--out', str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return out


def test_ablation_of_the_robust_law(results):
    with open(results / 'ablation.json', encoding='utf-8') as stream:
        rows = json.load(stream)['rows']
    assert len(rows) == 2 * 2 * 3 * 6  # scenarios x noise x plants x variants
    by = {(r['scenario'], r['noise'], r['plant'], r['variant']): r['leader_rms_m_mean']
          for r in rows}
    for scenario in ('circle', 'daisy'):
        # The feedforward correction is what recovers a wheel-radius mismatch.
        assert by[(scenario, 'off', 'radius_-20%', 'shipped')] < 0.5 * by[
            (scenario, 'off', 'radius_-20%', 'no_feedforward_correction')]
    assert '| circle | on | radius_-20% |' in (results / 'ablation.md').read_text()


def test_controller_study_tables(results):
    with open(results / 'controllers.json', encoding='utf-8') as stream:
        data = json.load(stream)
    rows = data['rows']
    # 2 scenarios x 2 noise x 2 plants x 4 controllers, plus 2 x 2 raw-measurement rows.
    assert len(rows) == 36
    assert data['meta']['replications'] == 3 and data['meta']['quick'] is True
    assert all(r['leader_rms_m_n'] == 3 for r in rows)
    by = {(r['scenario'], r['noise'], r['plant'], r['controller'], r['feedback']): r
          for r in rows}
    for scenario in ('circle', 'daisy'):
        estimate = by[(scenario, 'on', 'nominal', 'pid', 'estimate')]['leader_rms_m_mean']
        raw = by[(scenario, 'on', 'nominal', 'pid', 'measurement')]['leader_rms_m_mean']
        assert estimate < raw  # the pose KF lowers the tracking error under noise
        mismatch = by[(scenario, 'off', 'radius_-20%', 'pid', 'estimate')]['leader_rms_m_mean']
        nominal = by[(scenario, 'off', 'nominal', 'pid', 'estimate')]['leader_rms_m_mean']
        assert mismatch > nominal
    text = (results / 'controllers.md').read_text()
    assert '| off | nominal | ga_kf_rbfnn | estimate |' in text
    assert (results / 'controllers.csv').read_text().count('\n') == 37


def test_ga_study_is_a_fair_comparison(results):
    with open(results / 'ga_study.json', encoding='utf-8') as stream:
        data = json.load(stream)
    assert data['evaluations']['levy'] == data['evaluations']['fixed'] == 10 + 10 * 9
    assert len(data['best_history']['levy']) == len(data['seeds']) == 3
    for runs in data['best_history'].values():
        for history in runs:
            assert all(b <= a for a, b in zip(history, history[1:]))
    assert os.path.getsize(results / 'ga_study.png') > 10_000


def test_delay_study_shows_the_chain_accumulating_delay(results):
    with open(results / 'delay_study.json', encoding='utf-8') as stream:
        rows = json.load(stream)['rows']
    cell = {(r['topology'], r['robots'], r['delay_ms'], r['predict']): r['max_rms_m']
            for r in rows}
    assert len(rows) == 2 * 2 * 2 * 2
    for robots in (3, 5):
        for predict in (True, False):
            assert cell[('chain', robots, 100.0, predict)] > cell[('broadcast', robots, 100.0,
                                                                  predict)]
        assert cell[('broadcast', robots, 100.0, True)] < cell[('broadcast', robots, 100.0,
                                                                False)]
    assert cell[('chain', 5, 100.0, True)] > cell[('chain', 3, 100.0, True)]
