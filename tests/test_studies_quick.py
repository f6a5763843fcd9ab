"""scripts/results.sh --quick over the offline studies: they run end to end, into a scratch
folder, and their numbers hang together."""

import json
import os
import subprocess

import pytest

pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


COMMITTED = os.path.join(ROOT, 'docs', 'results')
STUDIES = ('controllers', 'ablation', 'optimizers', 'delay', 'consensus')


@pytest.fixture(scope='module')
def quick_run(tmp_path_factory):
    """``results.sh --quick --only <the studies>`` without ``--out``: a scratch folder."""
    scratch = tmp_path_factory.mktemp('scratch')
    before = {name: os.path.getmtime(os.path.join(COMMITTED, name))
              for name in os.listdir(COMMITTED)}
    done = subprocess.run([os.path.join(ROOT, 'scripts', 'results.sh'), '--quick', '--only',
                           *STUDIES], capture_output=True, text=True, timeout=900,
                          stdin=subprocess.DEVNULL, env=dict(os.environ, TMPDIR=str(scratch)))
    assert done.returncode == 0, done.stdout + done.stderr
    return scratch, done.stdout, before


@pytest.fixture(scope='module')
def results(quick_run):
    scratch, _, _ = quick_run
    folders = list(scratch.glob('results-quick.*'))
    assert len(folders) == 1
    return folders[0]


def work(results, stage):
    """A stage's work folder, where a study's own Markdown, CSV and figure stay."""
    return results / '.work' / stage


def test_ablation_of_the_robust_law(results):
    with open(results / 'ablation.json', encoding='utf-8') as stream:
        rows = json.load(stream)['rows']
    assert len(rows) == 2 * 2 * 3 * 10  # scenarios x noise x plants x variants
    by = {(r['scenario'], r['noise'], r['plant'], r['variant']): r['leader_rms_m_mean']
          for r in rows}
    followers = {(r['scenario'], r['noise'], r['plant'], r['variant']): r['follower_rms_m_mean']
                 for r in rows}
    for scenario in ('circle', 'daisy'):
        # The feedforward correction is what recovers a wheel-radius mismatch.
        assert by[(scenario, 'off', 'radius_-20%', 'shipped')] < 0.5 * by[
            (scenario, 'off', 'radius_-20%', 'no_feedforward_correction')]
        # The noise schedule and the instrumental plant gain carry the noisy nominal cell.
        for variant in ('no_noise_schedule', 'network_plant_gain'):
            assert by[(scenario, 'on', 'nominal', 'shipped')] < 0.8 * by[
                (scenario, 'on', 'nominal', variant)]
        # The lead carries the motor lag; the bandwidth floor the noisy followers (most of all
        # under the lag: docs/RESULTS.md, ablation).
        assert by[(scenario, 'off', 'lag_0.1s', 'shipped')] < 0.5 * by[
            (scenario, 'off', 'lag_0.1s', 'no_lead')]
        assert followers[(scenario, 'on', 'lag_0.1s', 'shipped')] < 0.9 * followers[
            (scenario, 'on', 'lag_0.1s', 'no_bandwidth_floor')]
    table = (work(results, 'ablation') / 'ablation.md').read_text()
    assert '| circle | on | radius_-20% |' in table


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
    text = (work(results, 'controllers') / 'controllers.md').read_text()
    assert '| off | nominal | ga_kf_rbfnn | estimate |' in text
    assert (work(results, 'controllers') / 'controllers.csv').read_text().count('\n') == 37
    assert data['provenance']['quick'] is True
    assert data['provenance']['regenerate'] == 'scripts/results.sh --quick --only controllers'


def test_optimizer_study_is_a_fair_comparison(results):
    with open(results / 'optimizers.json', encoding='utf-8') as stream:
        data = json.load(stream)
    assert set(data['variants']) == {'ga_levy', 'ga_fixed', 'ga_levy_step', 'cmaes', 'de'}
    for variant, runs in data['runs'].items():
        assert len(runs) == len(data['seeds']) == 2
        for run in runs:
            # 4 batches of 6; the GA does not re-score its elite on this deterministic fitness.
            assert run['evaluations'] == (6 + 3 * 5 if variant.startswith('ga') else 24)
            assert all(b <= a for a, b in zip(run['curve'], run['curve'][1:]))
            assert run['curve'][-1] == run['best_fitness']
            assert run['daisy'] > 0.0 and run['validation'] > 0.0
    assert 'levy_minus_fixed' in data
    assert '| cmaes |' in (work(results, 'optimizers') / 'optimizers.md').read_text()
    assert os.path.getsize(results / 'optimizers.png') > 10_000


def test_consensus_study_covers_every_cell(results):
    with open(results / 'consensus.json', encoding='utf-8') as stream:
        data = json.load(stream)
    rows = data['rows']
    assert len(rows) == 2 * 2 * 2 * 6   # sizes x delays x noise x controllers
    assert all(r['runs'] == 2 for r in rows)
    tuned = data['meta']['tuned_gains']
    assert set(tuned) == {'broadcast_pid', 'consensus_line_first', 'consensus_ring_first',
                          'consensus_line_all', 'consensus_ring_all'}
    cell = {(r['controller'], r['robots'], r['delay_ms'], r['noise']): r['max_rms_m']
            for r in rows}
    # Pinned to the first follower only, the leader's motion needs N - 1 hops.
    assert cell[('consensus_line_first', 5, 100.0, False)] > cell[('consensus_line_first', 3,
                                                                   100.0, False)]
    assert data['verdict']['tuner'][1] == 8
    assert os.path.getsize(results / 'consensus.png') > 10_000


def test_quick_mode_without_out_leaves_the_committed_results_alone(quick_run, results):
    _, stdout, before = quick_run
    assert f'[results] writing to {results}' in stdout
    assert {name: os.path.getmtime(os.path.join(COMMITTED, name))
            for name in os.listdir(COMMITTED)} == before
    assert sorted(p.name for p in results.glob('*.json')) == sorted(f'{s}.json' for s in STUDIES)


def test_delay_study_shows_the_chain_accumulating_delay(results):
    with open(results / 'delay.json', encoding='utf-8') as stream:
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
