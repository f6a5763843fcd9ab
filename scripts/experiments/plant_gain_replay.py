#!/usr/bin/env python3
"""Replay a recorded run's leader through the tuner's adapter and compare with what it sent.

    scripts/experiments/plant_gain_replay.py RUN_DIR [RUN_DIR ...] [--artifact FILE]
                                             [--robot leader] [--from 10] [--json FILE]

From each run's bag: the robot's broadcast estimates, its ``/<robot>/cmd`` commands (paired by
stamp, as the tuner pairs them) and its references. Every pair is stepped, in stamp order,
through a fresh :class:`~gakf_tuner.tuner_node.FormationTuning` of the artifact (default: the
shipped one), the tuner's own pair step, with the references stamped at or before the pair's.
Printed per run, from ``--from`` seconds on: the standard deviation of the replayed plant
gain and of the one on ``/<robot>/gains``, the tuner's step count (its last diagnostics)
against the pairs, and how much of the robot's along-track error the sent plant gain
explains (the correlation of the 0.5 s means of the along-track error and of
``(1/g - 1) |s_r_dot| / K_P``, what a feedforward divided by a wrong ``g`` leaves against a
loop of bandwidth ``K_P``).
"""

import argparse

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from diagnostic_msgs.msg import DiagnosticArray

from formation_broadcast.bag import read_messages
from gakf_tuner.artifact import load_artifact
from gakf_tuner.tuner_node import FormationTuning, default_artifact
from omni_robot.messages import pose_velocity_from_odometry, stamp_ns
from omni_robot.results import emit_json

#: Window (s) of the means whose correlation is reported.
MEAN_WINDOW_S = 0.5


def read_run(run, robot):
    """Estimates, commands by stamp, references ``(pose, velocity, stamp)``, the sent gains
    (receive time, plant gain x, K_P x) and the tuner's last step count of ``robot``, from one
    run's bag."""
    estimates, commands, references, gains, steps = [], {}, [], [], None
    topics = ['/formation/odom', f'/{robot}/cmd', f'/{robot}/reference', f'/{robot}/gains',
              '/diagnostics']
    for topic, _, log_time, _, data in read_messages(f'{run}/bag', topics=topics):
        if topic == '/formation/odom':
            msg = deserialize_message(data, Odometry)
            if msg.child_frame_id == robot:
                estimates.append((stamp_ns(msg.header.stamp),
                                  pose_velocity_from_odometry(msg)[0]))
        elif topic.endswith('/cmd'):
            msg = deserialize_message(data, TwistStamped)
            commands[stamp_ns(msg.header.stamp)] = np.array(
                [msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z])
        elif topic.endswith('/reference'):
            msg = deserialize_message(data, Odometry)
            references.append((*pose_velocity_from_odometry(msg), stamp_ns(msg.header.stamp)))
        elif topic.endswith('/gains'):
            msg = deserialize_message(data, Float64MultiArray)
            gains.append((log_time, msg.data[9] if len(msg.data) > 9 else 1.0, msg.data[0]))
        else:
            for status in deserialize_message(data, DiagnosticArray).status:
                values = {kv.key: kv.value for kv in status.values}
                # The tuner reports every robot (hardware_id): this robot's count only.
                if 'tuner' in status.name and status.hardware_id == robot \
                        and 'steps' in values:
                    steps = int(values['steps'])
    return sorted(estimates, key=lambda e: e[0]), commands, references, np.array(gains), steps


def replay(parameters, estimates, commands, references, reference_timeout=0.5,
           max_wheel_speed=30.0):
    """``(stamp_ns, plant gain x)`` of every pair stepped through a fresh
    :class:`~gakf_tuner.tuner_node.FormationTuning` of one robot (the tuner's own pair step),
    each reference added once the pairs reach its stamp."""
    formation = FormationTuning(parameters, ['robot'])
    tuning = formation.tuning['robot']
    added, out = 0, []
    for stamp, pose in estimates:
        while added < len(references) and references[added][2] <= stamp:
            tuning.add_reference(*references[added], reference_timeout)
            added += 1
        if stamp not in commands:
            continue
        tuning.estimates.append((stamp, pose))
        tuning.commands[stamp] = commands[stamp]
        formation.adapt(reference_timeout, max_wheel_speed)
        out.append((stamp, formation.plant_gain('robot')[0]))
    return np.array(out, dtype=float)


def explained(run, robot, gains, start_s):
    """Correlation of the along-track error's and the plant-gain error's window means."""
    truth = np.load(f'{run}/ground_truth.npz')
    t, pose = truth[f'{robot}_t'], truth[f'{robot}_pose']
    rt = truth['reference_t']
    reference = np.stack([np.interp(t, rt, truth['reference_pose'][:, i]) for i in range(2)], 1)
    velocity = np.stack([np.interp(t, rt, truth['reference_velocity'][:, i]) for i in range(2)],
                        1)
    speed = np.linalg.norm(velocity, axis=1)
    along = np.sum((pose[:, :2] - reference) * velocity, axis=1) / np.maximum(speed, 1e-6)
    g = np.interp(t, gains[:, 0] * 1e-9, gains[:, 1])
    kp = np.interp(t, gains[:, 0] * 1e-9, gains[:, 2])
    predicted = (1.0 / g - 1.0) * speed / kp
    keep = t >= t[0] + start_s
    width = max(int(round(MEAN_WINDOW_S / np.median(np.diff(t)))), 1)
    kernel = np.ones(width) / width
    return float(np.corrcoef(np.convolve(along[keep], kernel, 'valid'),
                             np.convolve(predicted[keep], kernel, 'valid'))[0, 1])


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('runs', nargs='+')
    parser.add_argument('--artifact', help='default: the shipped one')
    parser.add_argument('--robot', default='leader')
    parser.add_argument('--from', dest='start_s', type=float, default=10.0)
    parser.add_argument('--json', help='write the rows here')
    args = parser.parse_args(argv)
    parameters = load_artifact(args.artifact or default_artifact())[0]
    rows = {}
    for run in args.runs:
        estimates, commands, references, gains, steps = read_run(run, args.robot)
        replayed = replay(parameters, estimates, commands, references)
        start_ns = estimates[0][0] + args.start_s * 1e9
        rows[run] = {
            'pairs': sum(stamp in commands for stamp, _ in estimates), 'tuner_steps': steps,
            'replayed_plant_gain_std': float(np.std(replayed[replayed[:, 0] >= start_ns, 1])),
            'sent_plant_gain_std': float(np.std(gains[gains[:, 0] >= start_ns, 1])),
            'along_track_correlation': explained(run, args.robot, gains, args.start_s)}
        r = rows[run]
        print(f"{run}: {r['tuner_steps']} tuner steps of {r['pairs']} pairs; plant gain std "
              f"replayed {r['replayed_plant_gain_std'] * 100:.2f} %, sent "
              f"{r['sent_plant_gain_std'] * 100:.2f} %; along-track error vs plant-gain error "
              f"r = {r['along_track_correlation']:.2f}")
    if args.json:
        emit_json(rows, args.json)


if __name__ == '__main__':
    main()
