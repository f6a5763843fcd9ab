#!/usr/bin/env python3
"""What the adapter does inside one controller-study cell: errors, noise estimate, gains.

    scripts/experiments/adaptation_trace.py [--artifact FILE] [--cell circle/on/nominal ...]
                                            [--set NAME=VALUE ...] [--replications 3]
                                            [--follower-lead half_tick|own|leader|SECONDS]

Runs the controller study's offline formation (:mod:`gakf_tuner.formation_sim`) with an
artifact (default: the shipped one), optionally with options of its ``adaptation`` block
changed (``--set plant_gain_estimate=network``, ``--set initial_lead=0.11``), and prints per
cell the mean leader and follower RMS and, for the leader and follower 1 of the first
replication at a few trajectory times, the noise estimate ``sqrt(n)``, the schedule's ``rho``,
the applied ``K_P`` (x) and the plant gain on x, y, theta.
"""

import argparse
from dataclasses import replace
import sys

import numpy as np

from gakf_tuner.artifact import load_artifact
from gakf_tuner.controller_study import NOISE, PLANTS, SCENARIOS
from gakf_tuner.formation_sim import FOLLOWER_LEADS, FormationCase, simulate_formation
from gakf_tuner.tuner_node import default_artifact

TIMES_S = (5.0, 10.0, 20.0, 39.0)


def changed(artifact, assignments):
    """The artifact with ``NAME=VALUE`` options of its adaptation block replaced."""
    values = {}
    for assignment in assignments:
        name, _, text = assignment.partition('=')
        default = getattr(artifact.adaptation, name)  # AttributeError names an unknown one
        if isinstance(default, bool):
            if text not in ('true', 'false'):
                raise ValueError(f'{name} takes true or false, got {text!r}')
            values[name] = text == 'true'
        else:
            values[name] = text if isinstance(default, str) else float(text)
    return replace(artifact, adaptation=replace(artifact.adaptation, **values))


def trace(artifact, cell, replications, follower_lead='half_tick'):
    """Mean RMS (mm) and the adapter's state at :data:`TIMES_S` for one cell."""
    scenario, noise, plant = cell.split('/')
    case = FormationCase(duration_s=40.0, **SCENARIOS[scenario], **NOISE[noise], **PLANTS[plant])
    samples = {}

    def observe(time_s, adapter):
        for t in TIMES_S:
            if abs(time_s - t) < 0.5 * case.dt:
                samples[t] = (np.sqrt(adapter.noise_variance[0]), adapter.bandwidth_factor[0],
                              adapter.kp[0, :, 0], adapter.plant_gain[0].copy(),
                              adapter.lead[0, 0, 0])
    result = simulate_formation(case, replications, 0, adapter_parameters=artifact,
                                observe=observe, follower_lead=follower_lead)
    return (1e3 * float(np.mean(result['leader_rms_m'])),
            1e3 * float(np.mean(result['follower_rms_m']))), samples


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--artifact', help='artifact YAML (default: the shipped one)')
    parser.add_argument('--cell', nargs='+', default=['daisy/on/nominal'],
                        help='scenario/noise/plant, e.g. circle/off/lag_0.1s')
    parser.add_argument('--set', nargs='*', default=[], dest='assignments',
                        help='adaptation options NAME=VALUE to change')
    parser.add_argument('--replications', type=int, default=3)
    parser.add_argument('--follower-lead', default='half_tick',
                        help=f"the followers' feedforward lead: {', '.join(FOLLOWER_LEADS)} or "
                             'seconds (default half_tick, what the study and the tuner use)')
    args = parser.parse_args(argv)
    artifact = changed(load_artifact(args.artifact or default_artifact())[0], args.assignments)
    for cell in args.cell:
        follower_lead = args.follower_lead if args.follower_lead in FOLLOWER_LEADS \
            else float(args.follower_lead)
        (leader, follower), samples = trace(artifact, cell, args.replications, follower_lead)
        print(f'{cell}: leader {leader:.3f} mm, followers {follower:.3f} mm')
        for t, (noise, rho, kp, gain, lead) in sorted(samples.items()):
            print(f'  t {t:4.1f} s  sqrt(n) leader {1e6 * noise[0]:.3g} / follower_1 '
                  f'{1e6 * noise[1]:.3g} um  rho {rho[0]:.3f} / {rho[1]:.3f}  K_P x '
                  f'{kp[0]:.2f} / {kp[1]:.2f}  plant gain leader {np.round(gain[0], 3)}  '
                  f'lead leader {lead:.3f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
