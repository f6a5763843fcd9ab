"""``ros2 run gakf_tuner optimize``: evolve the KF-RBFNN adapter's initial parameters with the GA.

``--method cmaes`` or ``--method de`` searches the same chromosome, bounds and fitness with
a reference optimiser at the same budget (:mod:`gakf_tuner.optimizers`).

Prints one progress line per generation and writes the YAML artifact that the
tuner node loads. Example (the shipped artifact)::

    ros2 run gakf_tuner optimize --generations 150 --population 40 --seed 1 \\
        --scenario circle --out gakf_tuner/config/circle_artifact.yaml

By default every chromosome is scored on the noisy scenario set
(:func:`gakf_tuner.training.noisy_set`: the nominal robot and three mismatched ones with
noise, one noise-free mismatched run; fresh noise each generation, common to the generation;
the members combined by their geometric mean) with the scheduled law (the robust law, the
noise schedule and the instrumental plant gain); ``--law paper --set single`` is the paper's
law on one noise-free mismatched run (the artifact before issue 12).
"""

import argparse
from dataclasses import replace
import datetime
import shlex
import sys

import numpy as np
import yaml

import gakf_tuner
from gakf_tuner.artifact import save_artifact
from gakf_tuner.ga import OPERATORS, GAConfigError, GASettings
from gakf_tuner.optimizers import CMAES_SIGMA0, METHODS, check_budget, run_method
from gakf_tuner.levy import LevyError, mantegna_sigma
from gakf_tuner.adapter import AdaptationSettings
from gakf_tuner.rbf import TrainingSettings
from gakf_tuner.training import (Encoding, ScenarioSet, TrainingScenario, evaluate_population,
                                 noisy_set)


#: The robust law (docs/ALGORITHMS.md): gain identification, feedforward correction, and the
#: dead zone, leakage and increment penalty evolved as genes.
ROBUST = AdaptationSettings(identification='gain', feedforward_correction=True)
#: The scheduled law: the robust law with the instrumental plant gain, the normalised
#: feedforward lead and the bandwidth floor (the noise schedule's scale, the lead's rate and
#: initial value as genes).
SCHEDULED = AdaptationSettings(identification='gain', feedforward_correction=True,
                               plant_gain_estimate='instrument', lead_step='normalised',
                               bandwidth_floor=True)
#: Weight filter of the robust law: a slow random walk (q) and the velocity noise of a
#: differenced noisy estimate (r, in (m/s)^2), so the identified gain averages over ~seconds.
ROBUST_TRAINING = TrainingSettings(kf_process_noise=1e-7, kf_measurement_noise=0.1)


def training_scenarios(name_or_path, duration, which, seed, aggregate='geometric'):
    """The ScenarioSet (``which`` 'noisy', its members combined by ``aggregate``) or single
    TrainingScenario ('single') whose trajectory and start pose come from a formation scenario
    file."""
    from formation_broadcast.run_tools import scenario_path
    with open(scenario_path(name_or_path), encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    shared = {'trajectory': data['trajectory'], 'duration_s': duration,
              'start_pose': tuple(data['initial_poses']['leader'])}
    if which == 'single':
        return replace(TrainingScenario(), **shared)
    base = noisy_set(duration, seed, aggregate=aggregate)
    return replace(base, members=tuple(replace(m, **shared) for m in base.members),
                   validation=tuple(replace(m, **shared) for m in base.validation))


#: The gain laws ``--law`` offers (docs/ALGORITHMS.md, "Robust adaptation").
LAWS = ('scheduled', 'robust', 'robust-lead', 'paper')


def encoding_for(law, hidden):
    """The chromosome layout of the ``law`` (one of :data:`LAWS`)."""
    if law == 'paper':
        return Encoding(hidden=hidden)
    return Encoding(hidden=hidden, training=ROBUST_TRAINING,
                    adaptation=SCHEDULED if law == 'scheduled' else ROBUST, robust_genes=True,
                    lead_genes=law in ('scheduled', 'robust-lead'),
                    noise_genes=law == 'scheduled')


def fitness_for(encoding, scenarios):
    """``(fitness, noisy)``: the batched fitness of chromosomes of ``encoding`` on
    ``scenarios``; a ScenarioSet is noisy and scored on fresh draws per batch
    (``fitness(genes, batch)``)."""
    if isinstance(scenarios, ScenarioSet):
        def noisy_fitness(genes, batch):
            return evaluate_population(genes, encoding, scenarios, scenarios.draw(batch))
        return noisy_fitness, True
    return (lambda genes: evaluate_population(genes, encoding, scenarios)), False


def parse_arguments(argv):
    """Command-line options."""
    parser = argparse.ArgumentParser(prog='optimize', description=__doc__.split('\n')[0])
    parser.add_argument('--method', default='ga',
                        help=f"{'|'.join(METHODS)} (default ga, the paper's). Every method "
                             "gets generations+1 batches of population evaluations. cmaes: "
                             f"the cmaes library, genes scaled to [0, 1], sigma0 {CMAES_SIGMA0} "
                             "from the centre, population >= 4; de: SciPy's "
                             "differential_evolution (best1bin, mutation 0.5-1, recombination "
                             "0.7, deferred updating, no polish), population >= 5")
    parser.add_argument('--generations', type=int, default=150)
    parser.add_argument('--population', type=int, default=40)
    parser.add_argument('--operators', choices=OPERATORS, default='paper',
                        help="GA operators: paper (single-point crossover and mutation) or "
                             "levy (blend crossover, Lévy-step mutation)")
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--scenario', default='circle',
                        help='formation scenario name or YAML file (its trajectory and leader '
                             'start pose)')
    parser.add_argument('--duration', type=float, default=30.0,
                        help='training horizon of each run (s)')
    parser.add_argument('--set', choices=('noisy', 'single'), default='noisy', dest='which',
                        help='noisy: the scenario set (4 noisy plants and a noise-free one, '
                             'fresh draws every generation); single: one noise-free '
                             'mismatched run')
    parser.add_argument('--law', choices=LAWS, default='scheduled',
                        help="scheduled: the robust law with the loop's bandwidth following "
                             "the noise the pose filter sees, an instrumental-variable "
                             "plant gain and a feedforward lead identifying the motor lag; "
                             "robust: gain identification, "
                             "feedforward correction, dead zone, leakage, increment penalty; "
                             "robust-lead: robust with the per-axis gradient lead; paper: "
                             "the paper's gradient law")
    parser.add_argument('--hidden', type=int, default=5, help='hidden units per axis network')
    parser.add_argument('--fixed-probabilities', action='store_true',
                        help='keep p_c and p_m fixed (the baseline) instead of Lévy flights')
    parser.add_argument('--beta', type=float, default=1.5, help='Lévy index of eq. 10')
    parser.add_argument('--out', required=True, help='artifact YAML to write')
    parser.add_argument('--quiet', action='store_true', help='no per-generation lines')
    return parser.parse_args(argv)


def main(argv=None):
    """Entry point."""
    args = parse_arguments(sys.argv[1:] if argv is None else argv)
    try:
        check_budget(args.method, args.generations, args.population)
        settings = GASettings(generations=args.generations, population=args.population,
                              fixed_probabilities=args.fixed_probabilities, beta=args.beta,
                              operators=args.operators)
        scenarios = training_scenarios(args.scenario, args.duration, args.which, args.seed)
        encoding = encoding_for(args.law, args.hidden)
        mantegna_sigma(args.beta)
    except (GAConfigError, LevyError, OSError, KeyError, ValueError) as error:
        print(f'optimize: {error}', file=sys.stderr)
        return 2
    low, high = encoding.gene_bounds()

    def progress(batch, best, mean, spread, elapsed):
        if not args.quiet:
            print(f'gen {batch:4d}/{settings.generations} best {best:.6f} mean {mean:.6f} '
                  f'diversity {spread:.4f} elapsed {elapsed:7.1f} s', flush=True)

    fitness, noisy = fitness_for(encoding, scenarios)
    result = run_method(args.method, fitness, low, high, settings,
                        np.random.default_rng(args.seed), fresh_draws=noisy, progress=progress)
    provenance = {
        'method': args.method, 'optimizer': result.settings, 'seed': args.seed,
        'scenario': args.scenario,
        'law': args.law, 'training': scenarios.as_dict(),
        'best_fitness_rmse_m': result.best_fitness,
        'evaluations': result.evaluations, 'fitness_history': result.history,
        'command': 'ros2 run gakf_tuner optimize ' + shlex.join(
            sys.argv[1:] if argv is None else argv),
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'package_version': gakf_tuner.__version__,
    }
    if noisy and scenarios.validation:
        held_out = replace(scenarios, members=scenarios.validation, validation=())
        provenance['validation_fitness_rmse_m'] = float(evaluate_population(
            result.best_genes[None], encoding, held_out,
            held_out.draw(settings.generations + 1))[0])
        print(f"held-out validation fitness {provenance['validation_fitness_rmse_m']:.6f} m")
    save_artifact(args.out, encoding.decode(result.best_genes), provenance)
    print(f'best fitness (RMSE) {result.best_fitness:.6f} m after {result.evaluations} '
          f'evaluations; wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
