"""Ablation of the robust adaptation law (issue 12): each option of the artifact on and off.

``python -m gakf_tuner.ablation [--out DIR] [--quick]`` (``scripts/results.sh --only ablation``)

Runs the controller study's offline formation (:mod:`gakf_tuner.formation_sim`) with the
shipped artifact and with one change at a time to its ``adaptation`` block:

* ``shipped`` — as trained (feedforward correction, leakage, increment penalty, dead zone,
  and with the scheduled law the noise schedule, its bandwidth floor, the instrumental plant
  gain and the normalised lead);
* ``no_feedforward_correction`` — the identified plant gain is not handed to the controller;
* ``network_plant_gain`` — the network's per-axis gain instead of the instrumental one (if the
  artifact uses the instrument);
* ``no_noise_schedule`` — ``noise_scale`` 0: the gains as adapted, whatever the noise (if the
  artifact schedules);
* ``no_bandwidth_floor`` — the schedule without its floor (if the artifact has one);
* ``no_lead`` — no feedforward lead (rate and initial lead 0; if the artifact has a lead);
* ``no_leakage`` / ``no_increment_penalty`` — that coefficient set to 0;
* ``dead_zone_1cm`` — a dead zone of the sensor's noise level (the GA chose none);
* ``fixed`` — no adaptation at all (the artifact's initial gains, plant gain 1).

on the circle and the held-out daisy, noise on and off, on the nominal robot and two
mismatched ones (wheel radius −20 %, motor lag 0.1 s). Writes ``ablation.md`` and
``ablation.json`` (mean ± 95 % CI over the replications, the same noise draws for every
variant).
"""

import argparse
from dataclasses import replace
from functools import partial
import itertools
import json
import os
import sys
import time

from gakf_tuner.artifact import load_artifact
from gakf_tuner.controller_study import NOISE, PLANTS, SCENARIOS, mean_ci
from gakf_tuner.formation_sim import FormationCase, simulate_formation
from gakf_tuner.parallel import default_jobs, parallel_map

ABLATION_PLANTS = ('nominal', 'radius_-20%', 'lag_0.1s')


def variants(artifact):
    """``{name: (adapter parameters, adapt)}`` of the ablation."""
    settings = artifact.adaptation

    def changed(**fields):
        return replace(artifact, adaptation=replace(settings, **fields))
    result = {'shipped': artifact,
              'no_feedforward_correction': changed(feedforward_correction=False,
                                                   plant_gain_estimate='network')}
    if settings.plant_gain_estimate == 'instrument':
        result['network_plant_gain'] = changed(plant_gain_estimate='network')
    if settings.schedules_gains:
        result['no_noise_schedule'] = changed(noise_scale=0.0)
    if settings.bandwidth_floor:
        result['no_bandwidth_floor'] = changed(bandwidth_floor=False)
    if settings.uses_lead:
        result['no_lead'] = changed(lead_rate=0.0, initial_lead=0.0)
    result.update({'no_leakage': changed(leakage=0.0),
                   'no_increment_penalty': changed(increment_penalty=0.0),
                   'dead_zone_1cm': changed(dead_zone=0.01),
                   'fixed': None})
    return result


def cell_rows(cell, artifact, replications, duration, seed, steady_from_s=10.0):
    """The rows of one ``(scenario, noise, plant)`` cell: every variant on the same noise,
    the RMS errors over ``t >= steady_from_s``."""
    scenario, noise, plant = cell
    case = FormationCase(duration_s=duration, **SCENARIOS[scenario], **NOISE[noise],
                         **PLANTS[plant])
    rows = []
    for name, parameters in variants(artifact).items():
        if parameters is None:  # no adaptation: the initial gains, fixed
            metrics = simulate_formation(case, replications, seed, gains=(
                artifact.kp, artifact.ki, artifact.kd), steady_from_s=steady_from_s)
        else:
            metrics = simulate_formation(case, replications, seed, adapter_parameters=parameters,
                                         steady_from_s=steady_from_s)
        row = {'scenario': scenario, 'noise': noise, 'plant': plant, 'variant': name}
        for key in ('leader_rms_m', 'follower_rms_m'):
            mean, half, _ = mean_ci(metrics[key])
            row.update({f'{key}_mean': mean, f'{key}_ci95': half})
        rows.append(row)
    return rows


def run(quick, out_dir, artifact_path=None, seed=0, jobs=1):
    """Every variant on every cell (the cells on ``jobs`` processes); writes the results;
    returns the rows."""
    from gakf_tuner.tuner_node import default_artifact
    artifact, provenance = load_artifact(artifact_path or default_artifact())
    replications, duration = (3, 20.0) if quick else (10, 40.0)
    started = time.perf_counter()
    cells = itertools.product(SCENARIOS, NOISE, ABLATION_PLANTS)
    work = partial(cell_rows, artifact=artifact, replications=replications,
                   duration=duration, seed=seed)
    rows = [row for rows in parallel_map(work, cells, jobs) for row in rows]
    meta = {'quick': quick, 'replications': replications, 'duration_s': duration,
            'artifact_adaptation': artifact.adaptation.as_dict(),
            'artifact_fitness_m': provenance.get('best_fitness_rmse_m'),
            'wall_s': time.perf_counter() - started, 'jobs': jobs, 'seed': seed}
    write(rows, meta, out_dir)
    return rows, meta


def write(rows, meta, out_dir):
    """ablation.json and ablation.md."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, 'ablation.json'), 'w', encoding='utf-8') as stream:
        json.dump({'meta': meta, 'rows': rows}, stream, indent=2)
    names = list(dict.fromkeys(r['variant'] for r in rows))
    lines = ['# Ablation of the robust adaptation law', '',
             f"Command: `scripts/results.sh --only ablation"
             f"{' --quick' if meta['quick'] else ''}` ({meta['replications']} replications "
             f"per cell, {meta['duration_s']:g} s, wall {meta['wall_s']:.0f} s with "
             f"{meta.get('jobs', 1)} worker process(es) on the 2-core development machine). "
             "The controller study's offline formation; leader / "
             'follower RMS (mm) over t ≥ 10 s, mean ± 95 % CI. The shipped artifact\'s law: '
             f"`{json.dumps(meta['artifact_adaptation'])}`.", '',
             '| scenario | noise | plant | ' + ' | '.join(names) + ' |',
             '|---|---|---|' + '---|' * len(names)]
    for key in sorted({(r['scenario'], r['noise'], r['plant']) for r in rows},
                      key=lambda k: (list(SCENARIOS).index(k[0]), k[1],
                                     ABLATION_PLANTS.index(k[2]))):
        cells = []
        for name in names:
            row = next(r for r in rows if (r['scenario'], r['noise'], r['plant'],
                                           r['variant']) == (*key, name))
            cells.append(f"{row['leader_rms_m_mean'] * 1e3:.3g} / "
                         f"{row['follower_rms_m_mean'] * 1e3:.3g}")
        lines.append(f'| {key[0]} | {key[1]} | {key[2]} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    with open(os.path.join(out_dir, 'ablation.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='ablation', description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=os.path.join('runs', 'studies'))
    parser.add_argument('--quick', action='store_true', help='3 replications, 20 s')
    parser.add_argument('--artifact', help='GA artifact (default: the shipped one)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--jobs', type=int, default=default_jobs(),
                        help='worker processes for the cells (default: the CPUs; the results '
                             'do not depend on it)')
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f'--jobs must be >= 1, got {args.jobs}')
    rows, meta = run(args.quick, args.out, args.artifact, args.seed, args.jobs)
    print(f"wrote {len(rows)} rows to {args.out}/ablation.md in {meta['wall_s']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
