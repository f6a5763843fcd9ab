"""Diagnostic study of the feedforward lead (issue 12): which change wins which controller-study cell.

``python scripts/experiments/lead_study.py [--lead-artifact FILE] [--replications 3]
--out runs/lead_study``

Runs the controller study's 16 cells (circle and daisy, noise off and on, four plants; the
offline three-robot formation of :mod:`gakf_tuner.formation_sim`) for the study's fixed PID and
for variants of the adapter, and counts the cells where a variant is at or below the PID (mean
leader RMS, and mean follower RMS within 5 % noise off, at or below noise on):

* ``shipped`` - the shipped artifact;
* ``lead_artifact`` - an artifact trained with ``optimize --law robust-lead`` (if given);
* ``pid+identify`` and ``pid+identify+lead`` - diagnostics, not trained: the PID's own gains,
  no gain adaptation, the shipped network's centres and widths with zero weights (the
  identified plant gain starts at the nominal 1), and a lead fixed at the zero-order hold's
  half step (``dt / 2``) or adapted from there at rate 30 /m^2. They show what the
  identification and the lead can do with the PID's gains; they are not a tuned controller;
* ``gains K+identify+lead`` (with ``--diagnostic-gains kp,ki,kd``) - the last one with other
  fixed gains, to show what lower gains do under noise.

The PID gains are the controller study's (``docs/results/controllers.json``): the grid search on
the GA's scenario set, so the baseline is the one the study uses. Writes ``lead_study.json``
and ``lead_study.md``.
"""

import argparse
from dataclasses import replace
import itertools
import json
import os
import sys
import time

import numpy as np

from gakf_tuner.artifact import load_artifact
from gakf_tuner.controller_study import NOISE, PLANTS, SCENARIOS
from gakf_tuner.formation_sim import FormationCase, simulate_formation
from gakf_tuner.tuner_node import default_artifact

STUDY_JSON = os.path.join('docs', 'results', 'controllers.json')


def pid_gains(path=STUDY_JSON):
    """The controller study's fixed PID gains ``(kp, ki, kd)`` (3 values each)."""
    with open(path, encoding='utf-8') as stream:
        gains = json.load(stream)['meta']['pid_gains']
    return tuple(np.asarray(gains[name], dtype=float) for name in ('kp', 'ki', 'kd'))


def diagnostic(artifact, gains, lead_rate, dt=0.02):
    """The PID's gains held fixed, a network starting at the nominal plant, a lead from dt/2."""
    return replace(artifact, kp=gains[0], ki=gains[1], kd=gains[2], eta_gains=np.zeros(3),
                   weights=np.zeros_like(artifact.weights),
                   adaptation=replace(artifact.adaptation, lead_rate=lead_rate,
                                      initial_lead=dt / 2))


def wins(row):
    """At or below the PID: leader RMS, and follower RMS (within 5 % noise off)."""
    tolerance = 1.05 if row['noise'] == 'off' else 1.0
    return (row['leader_mm'] <= row['pid_leader_mm']
            and row['follower_mm'] <= tolerance * row['pid_follower_mm'])


def run(variants, gains, replications, duration, seed=0):
    """One row per variant and cell (means over the replications, in mm)."""
    rows = []
    for scenario, noise, plant in itertools.product(SCENARIOS, NOISE, PLANTS):
        case = FormationCase(duration_s=duration, **SCENARIOS[scenario], **NOISE[noise],
                             **PLANTS[plant])
        pid = simulate_formation(case, replications, seed, gains=gains)
        for name, parameters in variants.items():
            result = simulate_formation(case, replications, seed, adapter_parameters=parameters)
            row = {'variant': name, 'scenario': scenario, 'noise': noise, 'plant': plant,
                   'pid_leader_mm': 1e3 * float(np.mean(pid['leader_rms_m'])),
                   'pid_follower_mm': 1e3 * float(np.mean(pid['follower_rms_m'])),
                   'leader_mm': 1e3 * float(np.mean(result['leader_rms_m'])),
                   'follower_mm': 1e3 * float(np.mean(result['follower_rms_m']))}
            row['wins'] = wins(row)
            rows.append(row)
    return rows


def write(rows, meta, out):
    """lead_study.json and lead_study.md."""
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'lead_study.json'), 'w', encoding='utf-8') as stream:
        json.dump({'meta': meta, 'rows': rows}, stream, indent=2)
    names = list(dict.fromkeys(r['variant'] for r in rows))
    lines = ['# Feedforward lead: diagnostic cells', '',
             f"Command: `python scripts/experiments/lead_study.py{meta['arguments']}` "
             f"({meta['replications']} replications, {meta['duration_s']:g} s, wall "
             f"{meta['wall_s']:.0f} s on the 2-core development machine). Mean RMS in mm; "
             f"PID gains {meta['pid_gains']}. A cell is won when the leader RMS is at or below "
             "the PID's and the follower RMS too (within 5 % noise off).", '',
             '| scenario | noise | plant | PID leader | PID follower | '
             + ' | '.join(f'{n} leader | {n} follower' for n in names) + ' |',
             '|---|---|---|---|---|' + '---|---|' * len(names)]
    cells = {}
    for r in rows:
        cells.setdefault((r['scenario'], r['noise'], r['plant']), []).append(r)
    for (scenario, noise, plant), group in cells.items():
        first = group[0]
        marks = ' | '.join(f"{r['leader_mm']:.3g} | {r['follower_mm']:.3g}"
                           + ('' if r['wins'] else ' ✗') for r in group)
        lines.append(f"| {scenario} | {noise} | {plant} | {first['pid_leader_mm']:.3g} | "
                     f"{first['pid_follower_mm']:.3g} | {marks} |")
    lines += ['', 'Cells won (of 16): ' + ', '.join(
        f"{n} {sum(r['wins'] for r in rows if r['variant'] == n)}" for n in names), '']
    with open(os.path.join(out, 'lead_study.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--lead-artifact', help='an artifact trained with --law robust-lead')
    parser.add_argument('--replications', type=int, default=3)
    parser.add_argument('--duration', type=float, default=40.0)
    parser.add_argument('--diagnostic-gains', help='kp,ki,kd of one more diagnostic variant')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    shipped, _ = load_artifact(default_artifact())
    gains = pid_gains()
    variants = {'shipped': shipped}
    if args.lead_artifact:
        variants['lead_artifact'] = load_artifact(args.lead_artifact)[0]
    variants['pid+identify'] = diagnostic(shipped, gains, lead_rate=0.0)
    variants['pid+identify+lead'] = diagnostic(shipped, gains, lead_rate=30.0)
    if args.diagnostic_gains:
        kp, ki, kd = (float(v) for v in args.diagnostic_gains.split(','))
        variants[f'gains {kp:g},{ki:g},{kd:g}+identify+lead'] = diagnostic(
            shipped, tuple(np.full(3, v) for v in (kp, ki, kd)), lead_rate=30.0)
    rows = run(variants, gains, args.replications, args.duration)
    arguments = ''.join(f' {a}' for a in (argv if argv is not None else sys.argv[1:]))
    meta = {'replications': args.replications, 'duration_s': args.duration,
            'pid_gains': {k: float(g[0]) for k, g in zip(('kp', 'ki', 'kd'), gains)},
            'wall_s': time.perf_counter() - started, 'arguments': arguments}
    write(rows, meta, args.out)
    print(f"wrote {args.out}/lead_study.md: " + ', '.join(
        f"{n} {sum(r['wins'] for r in rows if r['variant'] == n)}/16" for n in variants))
    return 0


if __name__ == '__main__':
    sys.exit(main())
