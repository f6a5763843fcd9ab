"""scripts/results.sh: stages, provenance, the rendered pages and their check, bad input."""

import json
import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS_SH = os.path.join(ROOT, 'scripts', 'results.sh')
COMMITTED = os.path.join(ROOT, 'docs', 'results')
sys.path.insert(0, os.path.join(ROOT, 'scripts'))

from results_tool import provenance  # noqa: E402
from results_tool.render import BEGIN, END  # noqa: E402
from results_tool.run import figure_copies  # noqa: E402
from results_tool.sections import SECTIONS  # noqa: E402
from results_tool.stages import STAGES  # noqa: E402


def results_sh(*args):
    return subprocess.run([RESULTS_SH, *args], capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL)


@pytest.fixture
def pages(tmp_path):
    """A copy of the committed results and pages, to edit."""
    shutil.copytree(COMMITTED, tmp_path / 'docs' / 'results')
    shutil.copy(os.path.join(ROOT, 'docs', 'RESULTS.md'), tmp_path / 'docs' / 'RESULTS.md')
    shutil.copy(os.path.join(ROOT, 'README.md'), tmp_path / 'README.md')
    return tmp_path


def check(pages):
    return results_sh('--render', '--check', '--out', str(pages / 'docs' / 'results'),
                      '--pages', str(pages))


def test_every_stage_has_a_section_and_every_section_a_stage():
    assert [s.name for s in SECTIONS] == [s.name for s in STAGES]
    assert len({s.name for s in STAGES}) == len(STAGES)


def test_the_committed_pages_match_the_committed_results():
    done = results_sh('--render', '--check')
    assert done.returncode == 0, done.stderr
    assert '[results] the pages match the result files' in done.stdout


def test_the_committed_results_are_what_the_stages_write():
    names = {f'{s.name}.json' for s in STAGES}
    names |= {name for s in STAGES for name in figure_copies(s).values()}
    assert set(os.listdir(COMMITTED)) <= names
    assert len(os.listdir(COMMITTED)) <= 45
    page = open(os.path.join(ROOT, 'docs', 'RESULTS.md'), encoding='utf-8').read()
    for name in os.listdir(COMMITTED):
        assert f'results/{name}' in page, name
        if name.endswith('.json'):
            with open(os.path.join(COMMITTED, name), encoding='utf-8') as stream:
                block = provenance.check(json.load(stream), name)
            assert block['quick'] is False, name


def test_a_number_edited_in_a_result_file_fails_the_check(pages):
    path = pages / 'docs' / 'results' / 'bench_latency.json'
    data = json.loads(path.read_text())
    data['hop_vs_floor_p50'] = data['hop_vs_floor_p50'] * 1.37 + 0.01
    path.write_text(json.dumps(data))
    done = check(pages)
    assert done.returncode == 1
    assert 'the pages differ from what the result files give' in done.stderr


def test_a_number_edited_in_the_page_fails_the_check(pages):
    assert check(pages).returncode == 0
    page = pages / 'docs' / 'RESULTS.md'
    text = page.read_text()
    digit = next(i for i, c in enumerate(text) if c.isdigit() and i > text.index('## Claims'))
    page.write_text(text[:digit] + str((int(text[digit]) + 1) % 10) + text[digit + 1:])
    assert check(pages).returncode == 1


def test_a_number_edited_in_readme_table_fails_the_check(pages):
    readme = pages / 'README.md'
    text = readme.read_text()
    head, table = text.split(BEGIN)
    table, tail = table.split(END)
    digit = next(i for i, c in enumerate(table) if c.isdigit())
    table = table[:digit] + str((int(table[digit]) + 1) % 10) + table[digit + 1:]
    readme.write_text(head + BEGIN + table + END + tail)
    assert check(pages).returncode == 1


def test_render_writes_the_page_that_the_check_accepts(pages):
    (pages / 'docs' / 'RESULTS.md').write_text('edited by hand\n')
    done = results_sh('--render', '--out', str(pages / 'docs' / 'results'), '--pages', str(pages))
    assert done.returncode == 0, done.stderr
    assert check(pages).returncode == 0


@pytest.mark.parametrize('field, message', [
    ('commit', 'provenance.commit is missing'),
    ('machine', 'provenance.machine.cpus is missing'),
    ('date', 'provenance.date is missing'),
])
def test_a_missing_provenance_field_is_named_with_its_file(pages, field, message):
    path = pages / 'docs' / 'results' / 'cpu_speed.json'
    data = json.loads(path.read_text())
    del data['provenance'][field]
    path.write_text(json.dumps(data))
    done = check(pages)
    assert done.returncode == 2
    assert 'cpu_speed.json: ' + message in done.stderr


def test_malformed_provenance_fields_are_named():
    good = {'stage': 's', 'commands': ['c'], 'commit': 'a' * 40, 'dirty': False,
            'date': '2026-12-22T10:00:00Z', 'quick': False,
            'machine': {'cpus': 2, 'cpu_loop_ms': {'before': 100.0, 'after': 110.0}}}
    assert provenance.check({'provenance': good}, 'f.json') is good
    cases = [({'commit': 'abc'}, 'f.json: provenance.commit must be a 40-digit commit id'),
             ({'dirty': 'no'}, "f.json: provenance.dirty must be bool, not 'no'"),
             ({'date': 'yesterday'}, 'f.json: provenance.date must be YYYY-MM-DDTHH:MM:SSZ'),
             ({'commands': []}, 'f.json: provenance.commands must be a non-empty list'),
             ({'machine': {'cpus': True, 'cpu_loop_ms': {'before': 1, 'after': 1}}},
              'f.json: provenance.machine.cpus must be int, not True'),
             ({'machine': {'cpus': 2, 'cpu_loop_ms': {'before': 1}}},
              'f.json: provenance.machine.cpu_loop_ms.after is missing')]
    for change, message in cases:
        with pytest.raises(provenance.ProvenanceError, match=message.replace('.', r'\.')):
            provenance.check({'provenance': {**good, **change}}, 'f.json')
    with pytest.raises(provenance.ProvenanceError, match=r'^f\.json: provenance is missing$'):
        provenance.check({'rows': []}, 'f.json')


def test_an_unknown_stage_is_refused_with_the_valid_ones():
    done = results_sh('--only', 'controllers', 'no_such_stage')
    assert done.returncode == 2
    assert "unknown stage 'no_such_stage'" in done.stderr
    assert 'valid stages: offline_circle controllers' in done.stderr


def test_list_names_every_stage_and_the_one_that_needs_root():
    done = results_sh('--list')
    assert done.returncode == 0
    lines = done.stdout.splitlines()
    assert [line.split()[0] for line in lines] == [s.name for s in STAGES]
    assert [line for line in lines if '(needs root)' in line] == [
        line for line in lines if line.startswith('netns ')]


def test_quick_never_writes_the_committed_results():
    done = results_sh('--quick', '--only', 'offline_circle', '--out', COMMITTED)
    assert done.returncode == 2
    assert '--quick never writes docs/results' in done.stderr


@pytest.mark.slow
def test_a_quick_offline_stage_writes_its_file_with_provenance_and_nothing_else(tmp_path):
    before = {n: os.path.getmtime(os.path.join(COMMITTED, n)) for n in os.listdir(COMMITTED)}
    out = tmp_path / 'quick'
    done = results_sh('--quick', '--only', 'offline_circle', '--out', str(out))
    assert done.returncode == 0, done.stdout + done.stderr
    assert {n: os.path.getmtime(os.path.join(COMMITTED, n)) for n in os.listdir(COMMITTED)} \
        == before
    assert sorted(p.name for p in out.iterdir()) == ['.work', 'offline_circle.json']
    data = json.loads((out / 'offline_circle.json').read_text())
    block = provenance.check(data, 'offline_circle.json')
    assert block['quick'] is True and block['stage'] == 'offline_circle'
    assert block['regenerate'] == 'scripts/results.sh --quick --only offline_circle'
    assert [c.split()[:2] for c in block['commands']] == [
        ['python', 'scripts/experiments/offline_circle.py']] * 2
    assert all(v > 0 for v in block['machine']['cpu_loop_ms'].values())
    assert set(data) == {'provenance', 'noise_off', 'noise_on'}
    assert data['noise_on']['noise'] is True and data['noise_off']['noise'] is False
    assert '[results] 1/1 offline_circle' in done.stdout and 'left)' in done.stdout
