#!/usr/bin/env python3
"""Offline simulator speed: simulated seconds per wall second, one robot and a formation.

    scripts/bench/offline_sim.py --json FILE [--duration 60]

Runs the single-robot circle (RobotCore) and the three-robot formation with fixed gains and
with the GA-KF-RBFNN adapter (formation_sim), and reports x real time for each.
"""

import argparse
import os
import platform
import sys
import time

import numpy as np

from formation_broadcast.trajectories import Circle
from gakf_tuner.artifact import load_artifact
from gakf_tuner.formation_sim import FormationCase, simulate_formation
from gakf_tuner.tuner_node import default_artifact
from omni_robot.results import emit_json
from omni_robot.robot_core import RobotConfig, RobotCore
from omni_robot.simulation import simulate_tracking

GAINS = ((4.0, 4.0, 4.0), (0.5, 0.5, 0.5), (0.05, 0.05, 0.05))


def timed(function):
    started = time.perf_counter()
    function()
    return time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--duration', type=float, default=60.0)
    args = parser.parse_args()
    d = args.duration
    artifact, _ = load_artifact(default_artifact())
    single = timed(lambda: simulate_tracking(
        RobotCore(RobotConfig(), (1.25, -0.5, 0.0), np.random.default_rng(0)),
        Circle().sample, d, 0.02))
    fixed = timed(lambda: simulate_formation(FormationCase(duration_s=d), 1, 0, gains=GAINS))
    tuned = timed(lambda: simulate_formation(FormationCase(duration_s=d), 1, 0,
                                             adapter_parameters=artifact))
    batch = timed(lambda: simulate_formation(FormationCase(duration_s=d), 10, 0,
                                             adapter_parameters=artifact))
    report = {'simulated_s': d, 'dt_s': 0.02,
              'single_robot_x_realtime': d / single,
              'formation_3_robots_fixed_gains_x_realtime': d / fixed,
              'formation_3_robots_ga_kf_rbfnn_x_realtime': d / tuned,
              'formation_10_replications_ga_kf_rbfnn_x_realtime': 10 * d / batch,
              'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                          'numpy': np.__version__}}
    emit_json(report, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
