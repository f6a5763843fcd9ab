"""The ``provenance`` block every result file carries, and its check.

A reader can tell from it which code wrote a file, when, how to write it again, and how fast
the machine was at the time: this shared machine's speed moves 2-4x within an hour, so a
timing without the loop time beside it cannot be told from a regression.
"""

import datetime
import os
import platform
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts', 'bench'))
from cpu_speed import loop_ms  # noqa: E402  (scripts/bench/cpu_speed.py)

#: Repeats of the fixed loop per reading of the machine's speed (median taken).
LOOP_REPEATS = 5


class ProvenanceError(ValueError):
    """A result file's provenance block is missing or malformed."""


def machine_loop_ms():
    """Median thread CPU time (ms) of ``cpu_speed.py``'s fixed loop, over a few repeats."""
    return round(statistics.median(loop_ms() for _ in range(LOOP_REPEATS)), 1)


def git_state(root=ROOT):
    """The checkout's commit and whether its tree differs from it (untracked files aside)."""
    def git(*args):
        done = subprocess.run(['git', '-C', root, *args], capture_output=True, text=True)
        if done.returncode != 0:
            raise ProvenanceError(f'provenance needs the git checkout of the project: '
                                  f'`git {" ".join(args)}` failed: {done.stderr.strip()}')
        return done.stdout.strip()
    commit = git('rev-parse', 'HEAD')
    dirty = bool(git('status', '--porcelain', '--untracked-files=no'))
    return commit, dirty


def make(stage, commands, quick, elapsed_s, loop_before, loop_after, started):
    """The provenance block of one stage's file."""
    commit, dirty = git_state()
    return {
        'stage': stage,
        'regenerate': f"scripts/results.sh{' --quick' if quick else ''} --only {stage}",
        'commands': list(commands),
        'commit': commit,
        'dirty': dirty,
        'date': started.strftime('%Y-%m-%dT%H:%M:%SZ'),
        'elapsed_s': round(elapsed_s, 1),
        'quick': quick,
        'machine': {
            'cpus': os.cpu_count(),
            'arch': platform.machine(),
            'python': platform.python_version(),
            'cpu_loop_ms': {'before': loop_before, 'after': loop_after},
        },
    }


def now():
    """The current UTC time."""
    return datetime.datetime.now(datetime.timezone.utc)


def _field(block, dotted, kind, path):
    value = block
    for part in dotted.split('.'):
        if not isinstance(value, dict) or part not in value:
            raise ProvenanceError(f'{path}: provenance.{dotted} is missing')
        value = value[part]
    if not isinstance(value, kind) or isinstance(value, bool) and bool not in kind:
        names = ' or '.join(k.__name__ for k in kind)
        raise ProvenanceError(f'{path}: provenance.{dotted} must be {names}, not {value!r}')
    return value


def check(result, path):
    """Raise :class:`ProvenanceError` naming the file and the field if the block is unusable."""
    if not isinstance(result, dict) or 'provenance' not in result:
        raise ProvenanceError(f'{path}: provenance is missing')
    block = result['provenance']
    if not isinstance(block, dict):
        raise ProvenanceError(f'{path}: provenance must be a mapping')
    _field(block, 'stage', (str,), path)
    commands = _field(block, 'commands', (list,), path)
    if not commands or not all(isinstance(c, str) for c in commands):
        raise ProvenanceError(f'{path}: provenance.commands must be a non-empty list of strings')
    commit = _field(block, 'commit', (str,), path)
    if len(commit) != 40 or any(c not in '0123456789abcdef' for c in commit):
        raise ProvenanceError(f'{path}: provenance.commit must be a 40-digit commit id')
    _field(block, 'dirty', (bool,), path)
    date = _field(block, 'date', (str,), path)
    try:
        datetime.datetime.strptime(date, '%Y-%m-%dT%H:%M:%SZ')
    except ValueError:
        raise ProvenanceError(f'{path}: provenance.date must be YYYY-MM-DDTHH:MM:SSZ, '
                              f'not {date!r}') from None
    _field(block, 'quick', (bool,), path)
    _field(block, 'machine.cpus', (int,), path)
    for when in ('before', 'after'):
        _field(block, f'machine.cpu_loop_ms.{when}', (int, float), path)
    return block
