"""Controller study (issue 6): fixed PID vs RBF-PID (gradient) vs KF-RBFNN vs GA-KF-RBFNN.

``python -m gakf_tuner.controller_study [--out DIR] [--quick]`` (``scripts/results.sh --only controllers``)

For the circle and the daisy, noise off and on, the nominal plant and three
mismatched ones, runs an offline three-robot formation (:mod:`gakf_tuner.formation_sim`,
the nodes' cores) with each controller over independent noisy replications, and
writes ``controllers.md`` (mean ± 95 % CI), ``controllers.csv`` and ``controllers.json``.

Controllers (docs/RESULTS.md, "Controller study", states the same):

1. ``pid`` — fixed eq. 17 gains from a grid search (the same for the three axes) that
   minimises the GA's own fitness on the GA's own scenario set and noise draws: same data, same
   criterion, so the baseline is not picked to lose;
2. ``rbf_gradient`` — the adapter with a random network, eq. 9 gradient weights;
3. ``kf_rbfnn`` — the adapter with a random network, Kalman-trained weights;
4. ``ga_kf_rbfnn`` — the shipped artifact (trained on the circle: the daisy is held out).

2 and 3 start from the tuned PID gains and use the artifact's gain learning rates, so they
differ from 4 only in the network's initialisation (random vs GA) and from each other only
in the weight training.
"""

import argparse
import csv
from dataclasses import replace
import itertools
import json
import math
import os
import sys
import time

import numpy as np
from scipy import stats

from gakf_tuner.artifact import load_artifact
from gakf_tuner.formation_sim import FormationCase, simulate_formation
from gakf_tuner.training import Encoding, noisy_set, parameters_fitness

CONTROLLERS = ('pid', 'rbf_gradient', 'kf_rbfnn', 'ga_kf_rbfnn')
SCENARIOS = {
    'circle': {'trajectory': {'type': 'circle', 'radius': 1.75, 'omega': 0.35,
                              'heading': math.pi / 4},
               'start_poses': ((1.25, -0.5, 0.0), (0.3, 0.2, 0.0), (1.0, -1.6, 0.0))},
    'daisy': {'trajectory': {'type': 'daisy', 'heading': math.pi / 4},
              'start_poses': ((0.7, -0.4, 0.0), (-0.6, 0.4, 0.0), (0.3, -1.4, 0.0))},
}
PLANTS = {'nominal': {}, 'radius_-20%': {'wheel_radius_scale': 0.8},
          'lag_0.1s': {'motor_time_constant': 0.1}, 'slip_15%': {'slip': 0.15}}
NOISE = {'off': {}, 'on': {'sensor_sigma_xy': 0.01, 'sensor_sigma_theta': 0.01,
                           'wheel_speed_noise_std': 0.2}}
GRID = {'kp': (1.0, 2.0, 4.0, 8.0, 12.0, 16.0, 20.0), 'ki': (0.0, 0.5, 1.0, 2.0, 4.0, 5.0),
        'kd': (0.0, 0.1, 0.25, 0.5)}


def tune_pid(artifact, scenarios, noise):
    """Grid search of isotropic fixed gains on the GA's fitness and scenario set (the same
    noise draws for every candidate); returns ``(gains, fitness)``."""
    combos = np.array(list(itertools.product(GRID['kp'], GRID['ki'], GRID['kd'])))
    batch = len(combos)
    params = replace(artifact, **{
        name: np.broadcast_to(np.asarray(getattr(artifact, name)), (batch,) +
                              np.shape(getattr(artifact, name))).copy()
        for name in ('centres', 'widths', 'weights', 'eta_gains')},
        kp=np.repeat(combos[:, :1], 3, axis=1), ki=np.repeat(combos[:, 1:2], 3, axis=1),
        kd=np.repeat(combos[:, 2:], 3, axis=1),
        adaptation=replace(artifact.adaptation, feedforward_correction=False, noise_scale=0.0,
                           plant_gain_estimate='network'))
    fitness = scenarios.combine(parameters_fitness(params, scenarios, noise, adapt=False))
    best = int(np.argmin(fitness))
    kp, ki, kd = combos[best]
    return (np.full(3, kp), np.full(3, ki), np.full(3, kd)), float(fitness[best])


def random_adapter(artifact, gains, training, replications, seed):
    """Adapters with random networks (one per robot and replication) from the PID gains."""
    encoding = Encoding(hidden=artifact.weights.shape[-1], training=training)
    genes = encoding.random(np.random.default_rng(seed), replications * 3)
    params = encoding.decode(genes.reshape(replications, 3, -1))
    shape = (replications, 3, 3)
    return replace(params, kp=np.broadcast_to(gains[0], shape).copy(),
                   ki=np.broadcast_to(gains[1], shape).copy(),
                   kd=np.broadcast_to(gains[2], shape).copy(),
                   eta_gains=np.broadcast_to(artifact.eta_gains, shape).copy())


def run_controller(name, case, replications, seed, artifact, gains):
    """Metrics of one controller on one case."""
    if name == 'pid':
        return simulate_formation(case, replications, seed, gains=gains)
    if name == 'ga_kf_rbfnn':
        return simulate_formation(case, replications, seed, adapter_parameters=artifact)
    training = replace(artifact.training,
                       weight_training='gradient' if name == 'rbf_gradient' else 'kf')
    params = random_adapter(artifact, gains, training, replications, seed + 1)
    return simulate_formation(case, replications, seed, adapter_parameters=params)


def mean_ci(values):
    """Mean and half-width of the 95 % t-interval (nan values dropped; count kept)."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return float('nan'), float('nan'), 0
    if finite.size == 1:
        return float(finite[0]), float('nan'), 1
    half = stats.t.ppf(0.975, finite.size - 1) * np.std(finite, ddof=1) / math.sqrt(finite.size)
    return float(np.mean(finite)), float(half), int(finite.size)


def study(quick, out_dir, artifact_path=None, seed=0):
    """Run everything; write the result files; return the rows."""
    from gakf_tuner.tuner_node import default_artifact
    artifact, provenance = load_artifact(artifact_path or default_artifact())
    replications = 3 if quick else 10
    duration = 20.0 if quick else 40.0
    plants = {k: PLANTS[k] for k in (('nominal', 'radius_-20%') if quick else PLANTS)}
    started = time.perf_counter()
    training_set = noisy_set()
    gains, pid_fitness = tune_pid(artifact, training_set, training_set.draw(0))
    rows = []
    for scenario, noise, plant in itertools.product(SCENARIOS, NOISE, plants):
        case = FormationCase(duration_s=duration, **SCENARIOS[scenario], **NOISE[noise],
                             **plants[plant])
        for controller in CONTROLLERS:
            rows.append(summarise(scenario, noise, plant, controller, 'estimate',
                                  run_controller(controller, case, replications, seed,
                                                 artifact, gains)))
        if noise == 'on' and plant == 'nominal':
            raw = replace(case, control_on='measurement')
            for controller in ('pid', 'ga_kf_rbfnn'):
                rows.append(summarise(scenario, noise, plant, controller, 'measurement',
                                      run_controller(controller, raw, replications, seed,
                                                     artifact, gains)))
    meta = {'quick': quick, 'replications': replications, 'duration_s': duration,
            'pid_gains': {'kp': gains[0].tolist(), 'ki': gains[1].tolist(),
                          'kd': gains[2].tolist()},
            'pid_training_fitness_m': pid_fitness,
            'artifact_fitness_m': provenance.get('best_fitness_rmse_m', float('nan')),
            'wall_s': time.perf_counter() - started,
            'noise_on': NOISE['on'], 'plants': PLANTS, 'seed': seed}
    write_results(rows, meta, out_dir)
    return rows, meta


def summarise(scenario, noise, plant, controller, feedback, metrics):
    """One result row."""
    row = {'scenario': scenario, 'noise': noise, 'plant': plant, 'controller': controller,
           'feedback': feedback, 'resets': metrics['resets']}
    for key in ('leader_settling_s', 'leader_rms_m', 'follower_rms_m'):
        mean, half, count = mean_ci(metrics[key])
        row.update({f'{key}_mean': mean, f'{key}_ci95': half, f'{key}_n': count})
    return row


def _cell(row, key, scale=1.0):
    """``mean ± half-width`` of a row's metric (``never`` when no replication settled)."""
    mean, half, n = row[f'{key}_mean'], row[f'{key}_ci95'], row[f'{key}_n']
    if n == 0:
        return 'never'
    if math.isnan(half):
        return f'{mean * scale:.3g}'
    return f'{mean * scale:.3g} ± {half * scale:.2g}' if half * scale >= 1e-9 \
        else f'{mean * scale:.3g} ± 0'


def write_results(rows, meta, out_dir):
    """controllers.md, controllers.csv, controllers.json."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, 'controllers.json'), 'w', encoding='utf-8') as stream:
        json.dump({'meta': meta, 'rows': rows}, stream, indent=2)
    with open(os.path.join(out_dir, 'controllers.csv'), 'w', newline='', encoding='utf-8') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = ['# Controller study', '',
             f"Command: `scripts/results.sh{' --quick' if meta['quick'] else ''} --only controllers` "
             f"({meta['replications']} noisy replications per cell, {meta['duration_s']:g} s, "
             f"wall {meta['wall_s']:.0f} s on the 2-core development machine). "
             'Offline three-robot triangle formation built from the nodes\' cores. '
             'Mean ± 95 % CI (t); settling = leader position error below 5 cm for good '
             '(`never` if not within the run); RMS over t ≥ 10 s.', '',
             f"Fixed PID gains (grid search on the GA's scenario set and fitness): "
             f"kp {meta['pid_gains']['kp'][0]:g}, ki {meta['pid_gains']['ki'][0]:g}, "
             f"kd {meta['pid_gains']['kd'][0]:g} (fitness {meta['pid_training_fitness_m']:.4f} m; "
             f"the GA artifact reached {meta['artifact_fitness_m']:.4f} m). "
             'Noise on: sensor σ 1 cm / 0.01 rad, wheel speeds σ 0.2 rad/s.', '']
    for scenario in SCENARIOS:
        lines += [f'## {scenario}', '',
                  '| noise | plant | controller | feedback | leader settling (s) | '
                  'leader RMS (mm) | follower RMS (mm) |', '|---|---|---|---|---|---|---|']
        for row in (r for r in rows if r['scenario'] == scenario):
            lines.append(f"| {row['noise']} | {row['plant']} | {row['controller']} | "
                         f"{row['feedback']} | {_cell(row, 'leader_settling_s')} | "
                         f"{_cell(row, 'leader_rms_m', 1e3)} | "
                         f"{_cell(row, 'follower_rms_m', 1e3)} |")
        lines.append('')
    with open(os.path.join(out_dir, 'controllers.md'), 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='controller_study', description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=os.path.join('runs', 'studies'))
    parser.add_argument('--quick', action='store_true', help='3 replications, 20 s, 2 plants')
    parser.add_argument('--artifact', help='GA artifact (default: the shipped one)')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    rows, meta = study(args.quick, args.out, args.artifact, args.seed)
    print(f"wrote {len(rows)} rows to {args.out}/controllers.md in {meta['wall_s']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
