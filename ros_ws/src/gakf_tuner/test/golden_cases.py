"""Golden trajectories of the closed loop: per-step state of the code as it is, for refactors.

Each case runs one caller of the closed loop (the GA's :func:`~gakf_tuner.training.simulate`,
the compiled population kernel, the formation simulator, the network simulator) on a short
run and returns named arrays: the pose errors, the gains every step, the identified plant gain
and lead where the adapter has them, the resets of the divergence guard. ``test_golden.py``
recomputes every case and compares with ``data/closed_loop_golden.npz`` to 1e-12: a change
that moves any of them changed the law, not just its code.

    python ros_ws/src/gakf_tuner/test/golden_cases.py --write   # after an intended change

Cases: the shipped artifact on the nominal and the mismatched training plant, noise off and
on; a start far off the path that saturates the wheels; a weight bound the network's training
crosses (the divergence guard resets it); adaptation off; random chromosomes of two laws
through the compiled kernel and through the cores; the offline formation with the adapter and
with fixed gains; the network simulator's broadcast with the tuner and consensus with fixed
gains.
"""

import argparse
import os
import sys
from dataclasses import replace

import numpy as np

from gakf_tuner.artifact import load_artifact
from gakf_tuner.formation_sim import FormationCase, simulate_formation
from gakf_tuner.network_sim import NetworkCase, simulate_network
from gakf_tuner.optimize import encoding_for
from gakf_tuner.training import TrainingScenario, noisy_set, parameters_fitness, simulate

HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN = os.path.join(HERE, 'data', 'closed_loop_golden.npz')
SHIPPED = os.path.join(HERE, '..', 'config', 'circle_artifact.yaml')
#: Every case's length: long enough for the adapter to move every state it has.
DURATION_S = 6.0
NOISE = {'sensor_sigma_xy': 0.01, 'sensor_sigma_theta': 0.01, 'wheel_speed_noise_std': 0.2}


def shipped():
    """The shipped artifact's adapter parameters."""
    return load_artifact(SHIPPED)[0]


def training_run(name, parameters, scenario, adapt=True):
    """:func:`simulate` with its per-step record: errors, gains and the guard's resets."""
    rmse, errors, gains, resets = simulate(parameters, scenario, adapt=adapt, record=True)
    return {f'{name}.rmse': np.asarray(rmse), f'{name}.errors': errors,
            f'{name}.gains': gains, f'{name}.resets': np.asarray(resets)}


def training_cases():
    """Single runs of :func:`simulate` (the GA's closed loop through the node cores)."""
    artifact = shipped()
    nominal = TrainingScenario(duration_s=DURATION_S, wheel_radius_scale=1.0,
                               motor_time_constant=0.0)
    mismatched = TrainingScenario(duration_s=DURATION_S)
    # The guard trips when a network weight grows 10 % beyond the artifact's largest.
    diverging = replace(artifact, max_abs_weight=1.1 * np.abs(artifact.weights).max())
    cases = {}
    cases.update(training_run('nominal_clean', artifact, nominal))
    cases.update(training_run('nominal_noisy', artifact, replace(nominal, seed=3, **NOISE)))
    cases.update(training_run('mismatched_clean', artifact, mismatched))
    cases.update(training_run('mismatched_noisy', artifact, replace(mismatched, seed=4, **NOISE)))
    cases.update(training_run('saturating', artifact,
                              replace(nominal, start_pose=(-2.0, 2.5, 3.0))))
    cases.update(training_run('diverging', diverging, mismatched))
    cases.update(training_run('fixed', artifact, mismatched, adapt=False))
    return cases


def population_cases():
    """Random chromosomes of the paper's and the scheduled law on the noisy training set,
    through the compiled kernel and through the batched cores."""
    scenarios = noisy_set(duration_s=DURATION_S, seed=5)
    cases = {}
    for law in ('paper', 'scheduled'):
        encoding = encoding_for(law, hidden=5)
        parameters = encoding.decode(encoding.random(np.random.default_rng(11), 4))
        for compiled in (True, False):
            name = f"population.{law}.{'compiled' if compiled else 'cores'}"
            cases[name] = parameters_fitness(parameters, scenarios, compiled=compiled)
    return cases


def formation_cases():
    """The offline three-robot formation (controller study), adapting and fixed, noisy."""
    case = FormationCase(duration_s=DURATION_S, motor_time_constant=0.05, **NOISE)
    series = {'kp': [], 'plant_gain': [], 'lead': []}

    def observe(_, adapter):
        series['kp'].append(np.array(adapter.kp))
        series['plant_gain'].append(np.array(adapter.plant_gain))
        series['lead'].append(np.array(adapter.lead))

    adapting = simulate_formation(case, 2, seed=7, adapter_parameters=shipped(),
                                  steady_from_s=2.0, observe=observe)
    fixed = simulate_formation(case, 2, seed=7, gains=((4.0,) * 3, (2.0,) * 3, (0.0,) * 3),
                               steady_from_s=2.0)
    cases = {f'formation.{k}': np.array(v) for k, v in series.items()}
    for name, result in (('adapting', adapting), ('fixed', fixed)):
        cases.update({f'formation.{name}.{k}': np.asarray(v) for k, v in result.items()})
    return cases


def network_cases():
    """The consensus study's network simulator: a delayed, lossy single file of four."""
    case = NetworkCase(robots=4, delay_s=0.06, loss=0.2, noise=True, duration_s=DURATION_S,
                       steady_from_s=2.0)
    tuned = simulate_network(case, 'broadcast', 2, seed=9, adapter_parameters=shipped())
    consensus = simulate_network(case, 'consensus', 2, seed=9,
                                 gains=((2.0,) * 3, (1.0,) * 3, (0.0,) * 3))
    return {**{f'network.tuner.{k}': v for k, v in tuned.items()},
            **{f'network.consensus.{k}': v for k, v in consensus.items()}}


def all_cases():
    """Every golden case, by name."""
    return {**training_cases(), **population_cases(), **formation_cases(), **network_cases()}


def main(argv=None):
    """Command line: print a summary, or ``--write`` the golden file."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--write', action='store_true', help=f'write {GOLDEN}')
    args = parser.parse_args(argv)
    cases = all_cases()
    for name, value in cases.items():
        print(f'{name:<40} {np.shape(value)}')
    if args.write:
        os.makedirs(os.path.dirname(GOLDEN), exist_ok=True)
        np.savez_compressed(GOLDEN, **cases)
        print(f'wrote {GOLDEN} ({os.path.getsize(GOLDEN) / 1024:.0f} KiB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
