#!/usr/bin/env python3
"""One simulated robot's tick, and a throttled warning, in microseconds.

    scripts/bench/robot_tick.py --json FILE [--count 3000]

``robot_tick_us``: ``RobotNode._on_tick`` (control, plant, sensor, filter and its three
messages), in-process with a fresh reference and nobody subscribed; at 25 robots and 50 Hz a
container of two runs 1250 of these a second, the largest share of its CPU (issue 15).
``rclpy_throttled_warning_us``: a warning rclpy's ``throttle_duration_sec`` suppresses;
``warning_throttle_us``: the same through :class:`omni_robot.log_throttle.WarningThrottle`.
``core_step_us``: the robot's :class:`omni_robot.robot_core.RobotCore` step (controller, plant,
sensor, filter) for one robot and for a batch of 13 (a container's share at 25 robots);
``step_together_13_us``: 13 robots' own cores stepped as one batch by
:func:`omni_robot.core_batch.step_together` (what a container's robot timer does: their state
stacked, stepped, written back), against ``one_by_one_13_us``, each core's own step.
Medians of five batches.
"""

import argparse
import os
import platform
import sys

import numpy as np

from messages import per_call_us  # scripts/bench/messages.py, beside this script

#: The reference every measured step follows: pose, velocity, acceleration.
POSE, VELOCITY, ACCELERATION = [0.1, 0.2, 0.3], [0.2, 0.1, 0.05], [0.01, 0.0, 0.0]


def costs(count):
    """The figures of the module docstring."""
    import rclpy
    from omni_robot.log_throttle import WarningThrottle
    from omni_robot.robot_node import RobotNode
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    robot = RobotNode(context=context)
    try:
        robot.reference_is_fresh = lambda now: True  # as if a reference arrived every tick
        robot.reference = (np.array(POSE), np.array(VELOCITY),
                           robot.get_clock().now().nanoseconds * 1e-9)
        robot.reference_acceleration = np.array(ACCELERATION)
        logger, throttle = robot.get_logger(), WarningThrottle(robot.get_logger())
        logger.warning('throttled', throttle_duration_sec=3600.0)
        throttle.warning('site', 3600.0, 'throttled')
        return {'robot_tick_us': per_call_us(robot._on_tick, count),
                'core_step_us': core_step_costs(robot.core.config, count),
                **together_costs(robot.core.config, count // 10),
                'rclpy_throttled_warning_us': per_call_us(
                    lambda: logger.warning('throttled', throttle_duration_sec=3600.0), count),
                'warning_throttle_us': per_call_us(
                    lambda: throttle.warning('site', 3600.0, 'throttled'), count)}
    finally:
        robot.destroy_node()
        rclpy.shutdown(context=context)


def core_step_costs(config, count, sizes=(1, 13)):
    """``{robots: us}`` of one :meth:`RobotCore.step` of a batch of that many robots."""
    from omni_robot.robot_core import RobotCore
    costs = {}
    for size in sizes:
        core = RobotCore(config, np.zeros((size, 3)), np.random.default_rng(0))
        pose, velocity, acceleration = (np.tile(v, (size, 1)) for v in (POSE, VELOCITY,
                                                                        ACCELERATION))
        costs[str(size)] = per_call_us(
            lambda: core.step(pose, velocity, 0.02, acceleration), count)
    return costs


def together_costs(config, count, robots=13):
    """``step_together`` of ``robots`` cores against their steps one by one, in us a call."""
    from omni_robot.core_batch import step_together
    from omni_robot.robot_core import RobotCore
    cores = [RobotCore(config, np.array([0.1 * k, 0.0, 0.0]), np.random.default_rng(k))
             for k in range(robots)]
    requests = [(np.array(POSE), np.array(VELOCITY), 0.02, np.array(ACCELERATION))] * robots
    step_together(cores, requests)  # every controller past its first step
    return {f'step_together_{robots}_us': per_call_us(lambda: step_together(cores, requests),
                                                      count),
            f'one_by_one_{robots}_us': per_call_us(
                lambda: [core.step(*r) for core, r in zip(cores, requests)], count)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--count', type=int, default=3000)
    args = parser.parse_args()
    from omni_robot.results import emit_json
    emit_json({'machine': {'cpus': os.cpu_count(), 'python': platform.python_version()},
               'count': args.count, **costs(args.count)}, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
