"""Run stages: their commands, then their file with its provenance block."""

import json
import os
import shlex
import shutil
import subprocess
import sys
import time

from . import provenance
from .stages import PYTHON

ROOT = provenance.ROOT


class StageFailed(RuntimeError):
    """A stage's command exited non-zero or left no usable JSON."""


def _expand(argv, work, json_path):
    """A command's arguments with ``{work}`` and ``{json}`` filled in; ``python`` is this one."""
    expanded = [a.replace('{work}', work).replace('{json}', json_path) for a in argv]
    if expanded[0] == PYTHON:
        expanded[0] = sys.executable
    return expanded


def _shown(argv):
    """A command as a reader would type it from the repository's root."""
    shown = ['python' if a == sys.executable else os.path.relpath(a, ROOT)
             if os.path.isabs(a) and a.startswith(ROOT) else a for a in argv]
    return shlex.join(shown)


def shown_path(path):
    """A path relative to the repository when inside it, else absolute."""
    path = os.path.abspath(path)
    return os.path.relpath(path, ROOT) if path.startswith(ROOT + os.sep) else path


def _read_json(text, what):
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise StageFailed(f'{what} is not JSON: {error}') from None


def run_command(command, quick, work, index, log):
    """Run one command of a stage; returns (its shown command line, the JSON it left)."""
    json_path = os.path.join(work, f'command_{index}.json')
    argv = _expand(command.argv(quick), work, json_path)
    shown = _shown(argv)
    log.write(f'$ {shown}\n')
    log.flush()
    completed = subprocess.run(argv, cwd=ROOT, stdin=subprocess.DEVNULL, text=True,
                               stdout=subprocess.PIPE, stderr=log)
    log.write(completed.stdout)
    path = None if command.reads == '-' else \
        os.path.join(work, command.reads.replace('{json}', json_path))
    if completed.returncode != 0 and (path is None or not os.path.exists(path)):
        raise StageFailed(f'`{shown}` exited {completed.returncode} '
                          f'(log: {shown_path(log.name)})')
    if path is None:
        return shown, _read_json(completed.stdout, f'the output of `{shown}`')
    if not os.path.exists(path):
        raise StageFailed(f'`{shown}` wrote no {shown_path(path)}')
    with open(path, encoding='utf-8') as stream:
        result = _read_json(stream.read(), path)
    if completed.returncode != 0:
        # A run that failed one of its own checks still wrote its judgement: keep it, with
        # the exit code (its section then says what failed).
        result = {'exit_code': completed.returncode, **result}
    return shown, result


def run_stage(stage, quick, out, work_root):
    """Run every command of ``stage`` and write ``<out>/<stage>.json`` (and its figures)."""
    work = os.path.join(work_root, stage.name)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    started = provenance.now()
    loop_before = provenance.machine_loop_ms()
    begin = time.monotonic()
    shown, results = [], {}
    with open(os.path.join(work, 'stage.log'), 'w', encoding='utf-8') as log:
        for index, command in enumerate(stage.commands):
            line, result = run_command(command, quick, work, index, log)
            shown.append(line)
            results[command.key] = result
    elapsed = time.monotonic() - begin
    loop_after = provenance.machine_loop_ms()
    payload = results if stage.keyed() else results[stage.commands[0].key]
    if not isinstance(payload, dict):
        payload = {'result': payload}
    block = provenance.make(stage.name, shown, quick, elapsed, loop_before, loop_after, started)
    payload = {'provenance': block, **{k: v for k, v in payload.items() if k != 'provenance'}}
    os.makedirs(out, exist_ok=True)
    target = os.path.join(out, f'{stage.name}.json')
    with open(target + '.tmp', 'w', encoding='utf-8') as stream:
        json.dump(payload, stream, indent=1, default=float)
        stream.write('\n')
    os.replace(target + '.tmp', target)
    for source, name in figure_copies(stage).items():
        path = os.path.join(work, source)
        if not os.path.exists(path):
            raise StageFailed(f'{stage.name}: its figure {source} was not written')
        shutil.copyfile(path, os.path.join(out, name))
    return elapsed


def figure_copies(stage):
    """Work-folder figure -> name in the output folder."""
    if stage.copies:
        return dict(stage.copies)
    return {stage.figure: stage.figure} if stage.figure else {}


def previous_elapsed(stage, quick, out):
    """The stage's last elapsed time in ``out`` in the same mode, else its estimate."""
    try:
        with open(os.path.join(out, f'{stage.name}.json'), encoding='utf-8') as stream:
            block = json.load(stream)['provenance']
        if block['quick'] == quick:
            return float(block['elapsed_s'])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return float(stage.estimate_s[1 if quick else 0])


def clock(seconds):
    """``1h02m03s`` / ``2m03s`` / ``12s``."""
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f'{hours}h{minutes:02d}m{secs:02d}s'
    return f'{minutes}m{secs:02d}s' if minutes else f'{secs}s'


def run_stages(stages, quick, out, work_root, say=print):
    """Run ``stages`` in order, saying each one's time and the estimated time left.

    Returns the names of the stages that failed (a failure does not stop the others).
    """
    remaining = [previous_elapsed(s, quick, out) for s in stages]
    failed, begin = [], time.monotonic()
    for index, stage in enumerate(stages):
        left = sum(remaining[index:])
        say(f'[results] {index + 1}/{len(stages)} {stage.name}: {stage.summary} '
            f'(about {clock(remaining[index])}; elapsed {clock(time.monotonic() - begin)}, '
            f'about {clock(left)} left)')
        if stage.needs_root and os.geteuid() != 0:
            say(f'[results]   skipped: {stage.name} needs root (network namespaces); '
                f'run `sudo scripts/results.sh --only {stage.name}`')
            continue
        try:
            elapsed = run_stage(stage, quick, out, work_root)
        except (StageFailed, provenance.ProvenanceError) as error:
            failed.append(stage.name)
            say(f'[results]   FAILED: {error}')
            continue
        say(f'[results]   wrote {shown_path(os.path.join(out, stage.name + ".json"))} '
            f'in {clock(elapsed)}')
    say(f'[results] {len(stages) - len(failed)} of {len(stages)} stages done in '
        f'{clock(time.monotonic() - begin)}' + (f'; failed: {" ".join(failed)}' if failed else ''))
    return failed
