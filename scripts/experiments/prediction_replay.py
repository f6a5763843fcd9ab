#!/usr/bin/env python3
"""Replay a bag's leader broadcasts through the follower's predictor and measure its error.

    scripts/experiments/prediction_replay.py BAG [--window 0.3] [--no-mid-step] [--json FILE]

Feeds every leader message of ``/formation/odom`` in the bag (as the recorder received it,
after the fault relay if the run had one) to a :class:`BroadcastPredictor`, predicts the leader
to each receive time and compares with the leader's ground truth there (t >= 10 s). Reports the
RMS position error and its mean and spread along and across the leader's track. ``--no-mid-step``
leaves the broadcast velocity where the robot applied it (half a step before the stamp), the
comparison for the mid-step shift. Make the bag with e.g. ``scripts/run_formation.sh --loss 0.2
--delay 0.1 --seed 7 --handover off --out DIR``; run with the project's environment.
"""

import argparse
import sys

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from formation_broadcast import bag_checks
from formation_broadcast.bag import read_messages
from formation_broadcast.prediction import BroadcastPredictor
from formation_broadcast.scenario import LEADER
from omni_robot.messages import pose_velocity_from_odometry, stamp_to_seconds
from omni_robot.results import emit_json

STEADY_FROM_S = 10.0


class VelocityAsApplied(BroadcastPredictor):
    """The predictor without the mid-step shift of the broadcast velocity."""

    def half_period(self):
        return 0.0


def leader_broadcasts(bag):
    """``[(receive time s, stamp s, pose, velocity)]`` of the leader on /formation/odom."""
    rows = []
    for _, _, log_time, _, data in read_messages(bag, topics=['/formation/odom']):
        msg = deserialize_message(data, Odometry)
        if msg.child_frame_id == LEADER:
            pose, velocity = pose_velocity_from_odometry(msg)
            stamp = stamp_to_seconds(msg.header.stamp)
            rows.append((log_time * 1e-9, stamp, np.asarray(pose), np.asarray(velocity)))
    return rows


def replay(broadcasts, truth, predictor, max_horizon_s=0.35):
    """Along- and across-track errors (m) of the predictions at each receive time."""
    start = truth.times[0] + STEADY_FROM_S
    along, across = [], []
    for received, stamp, pose, velocity in broadcasts:
        predictor.add(pose, velocity, stamp)
        if received < start:
            continue
        predicted, moved = predictor.predict(received, max_horizon_s)
        error = predicted[:2] - [np.interp(received, truth.times, truth.values[:, k])
                                 for k in (0, 1)]
        direction = moved[:2] / max(np.linalg.norm(moved[:2]), 1e-9)
        along.append(error @ direction)
        across.append(direction[0] * error[1] - direction[1] * error[0])
    return np.array(along), np.array(across)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('bag')
    parser.add_argument('--window', type=float, default=0.3, help='acceleration window (s)')
    parser.add_argument('--no-mid-step', action='store_true',
                        help='do not move the broadcast velocity to the stamp')
    parser.add_argument('--json')
    args = parser.parse_args()
    data = bag_checks.load_bag(args.bag)
    broadcasts = leader_broadcasts(args.bag)
    kind = VelocityAsApplied if args.no_mid_step else BroadcastPredictor
    along, across = replay(broadcasts, data.truth[LEADER], kind(args.window))
    ages = [received - stamp for received, stamp, _, _ in broadcasts]
    result = {'broadcasts': len(broadcasts), 'mean_age_s': float(np.mean(ages)),
              'window_s': args.window, 'mid_step_shift': not args.no_mid_step,
              'rms_error_mm': 1e3 * float(np.sqrt(np.mean(along ** 2 + across ** 2))),
              'along_mean_mm': 1e3 * float(along.mean()), 'along_std_mm': 1e3 * float(along.std()),
              'across_mean_mm': 1e3 * float(across.mean()),
              'across_std_mm': 1e3 * float(across.std())}
    emit_json(result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
