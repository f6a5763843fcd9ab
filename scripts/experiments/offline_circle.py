#!/usr/bin/env python3
"""Offline (ROS-free) single-robot run on the paper's circle, with the robot node's cores.

    scripts/experiments/offline_circle.py [--duration 40] [--noise] [--seed 0] [--json FILE]

Start pose (1.25, -0.5, 0) — 0.71 m and 45 degrees off the circle's start
(1.75, 0, pi/4). Prints the settling time (position error below 5 cm for
good), the position error at 4 s, and the RMS/max error over t >= 10 s.
"""

import argparse
import sys

import numpy as np

from formation_broadcast.trajectories import Circle
from omni_robot.metrics import error_summary, position_error
from omni_robot.plant import PlantConfig
from omni_robot.results import emit_json
from omni_robot.robot_core import RobotConfig, RobotCore
from omni_robot.sensor import PoseSensor
from omni_robot.simulation import simulate_tracking

START_POSE = (1.25, -0.5, 0.0)


def run(duration, noise, seed, dt=0.02):
    """Metrics of one offline circle run."""
    config = RobotConfig()
    if noise:
        config = RobotConfig(sensor=PoseSensor(0.01, 0.01),
                             plant=PlantConfig(wheel_speed_noise_std=0.2))
    core = RobotCore(config, START_POSE, np.random.default_rng(seed))
    log = simulate_tracking(core, Circle().sample, duration, dt)
    error = position_error(log.true_pose, log.reference_pose)
    summary = error_summary(log.time, error, steady_from=10.0)
    return {'start_pose': list(START_POSE), 'noise': noise, 'seed': seed, 'dt_s': dt,
            'initial_error_m': float(error[0]),
            'error_at_4s_m': float(error[int(round(4.0 / dt))]),
            'settling_time_s': summary['settling_time_s'],
            'steady_rms_error_m': summary['rms_m'], 'steady_max_error_m': summary['max_m']}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=40.0)
    parser.add_argument('--noise', action='store_true', help='sensor 1 cm/0.01 rad, wheels 0.2 rad/s')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--json', help='also write the result here')
    args = parser.parse_args()
    result = run(args.duration, args.noise, args.seed)
    emit_json(result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
