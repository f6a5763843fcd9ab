#!/usr/bin/env python3
"""How a run's followers track: windowed errors, tick phase, and (with a bag) where the
error sits — in the reference or in the tracking, along or across the path.

    scripts/experiments/follower_tracking.py RUN_DIR [RUN_DIR ...] [--scenario FILE]
                                             [--window 4] [--from 12] [--start N]

For each run folder of ``scripts/run_formation.sh`` (``ground_truth.npz``, and ``bag/`` if it
was recorded) and each follower of the scenario (default: the installed circle):

* the RMS formation error (:class:`~formation_broadcast.run_metrics.RunMetrics`) in windows of
  ``--window`` s from t = 0, in mm;
* the median phase (ms) of its ticks after the leader's (the chord sag,
  ``test_run_metrics.py``);
* from the bag, over t >= ``--from``: its references against its slot at their stamps
  (leader ground truth (+) offset) and its ground truth against its slot, each along and
  across the leader's path (mean +- std, um), and the jitter of its references'
  acceleration (the difference of two references' velocities over their stamps, less its
  25-sample moving mean, RMS in m/s^2);
* with ``--start N`` and a bag: its first N formation errors after the trajectory's t = 0
  (``/<follower>/formation_error``: x, y in mm, theta in mrad), each with the newest
  ``K_P,y`` its gains had brought by then and its newest ``/<follower>/cmd`` (stamp and
  linear x, y): how the start went.
"""

import argparse
import glob
import os
import sys

import numpy as np

from formation_broadcast.formation import follower_reference
from formation_broadcast.run_metrics import RunMetrics, interpolate_pose
from formation_broadcast.scenario import LEADER, load_scenario
from formation_broadcast.leader_trajectory_node import default_scenario_file


def along_across(error, direction):
    """Mean and std (um) of ``error`` (N, 2) along and across unit-less ``direction``."""
    unit = direction / np.linalg.norm(direction, axis=1)[:, None]
    along = np.sum(error * unit, axis=1)
    across = error[:, 0] * unit[:, 1] - error[:, 1] * unit[:, 0]
    return [f'{1e6 * x.mean():.1f} ± {1e6 * x.std():.1f}' for x in (along, across)]


def read_bag(folder, followers):
    """``{topic: array of (stamp, x, y, theta, vx, vy, wz)}`` of the truth and references."""
    from mcap_ros2.reader import read_ros2_messages
    from omni_robot.messages import pose_velocity_from_odometry
    topics = [f'/{LEADER}/ground_truth'] + [f'/{f}/{k}' for f in followers
                                            for k in ('ground_truth', 'reference')]
    rows = {topic: [] for topic in topics}
    for path in sorted(glob.glob(os.path.join(folder, 'bag', '*.mcap'))):
        for m in read_ros2_messages(path, topics=topics):
            pose, velocity = pose_velocity_from_odometry(m.ros_msg)
            stamp = m.ros_msg.header.stamp
            rows[m.channel.topic].append((stamp.sec + stamp.nanosec * 1e-9, *pose, *velocity))
    return {topic: np.array(sorted(r)) for topic, r in rows.items() if r}


def report(folder, scenario, window_s, from_s):
    metrics = RunMetrics(LEADER, scenario.offsets, scenario.rate_hz, scenario.steady_from_s)
    metrics.load_timeseries(os.path.join(folder, 'ground_truth.npz'))
    t0 = metrics.reference.arrays()[0][0]
    leader_t = metrics.truth[LEADER].arrays()[0]
    print(folder)
    bag = read_bag(folder, scenario.offsets) if glob.glob(os.path.join(folder, 'bag', '*.mcap')) \
        else {}
    for name, offset in scenario.offsets.items():
        t, error = metrics.follower_error(name)
        edges = np.arange(0.0, t[-1], window_s)
        windows = [np.sqrt(np.mean(error[(t >= a) & (t < a + window_s)] ** 2)) * 1e3
                   for a in edges]
        ticks = metrics.truth[name].arrays()[0]
        ticks = ticks[(ticks > leader_t[0]) & (ticks < leader_t[-1])]
        phase = ticks - leader_t[np.searchsorted(leader_t, ticks) - 1]
        print(f'  {name}: RMS in {window_s:g}-s windows (mm) '
              + ' '.join(f'{w:.3f}' for w in windows)
              + f'; tick phase after the leader {1e3 * np.median(phase):.2f} ms')
        if not bag:
            continue
        lead = bag[f'/{LEADER}/ground_truth']

        def slot_at(stamps):
            pose = interpolate_pose(lead[:, 0], lead[:, 1:4], stamps)
            velocity = np.stack([np.interp(stamps, lead[:, 0], lead[:, 4 + k])
                                 for k in range(3)], axis=-1)
            return follower_reference(pose, velocity, offset)

        lines = []
        for kind in ('reference', 'ground_truth'):
            rows = bag[f'/{name}/{kind}']
            rows = rows[(rows[:, 0] - t0 >= from_s) & (rows[:, 0] < lead[-1, 0])]
            slot, slot_velocity = slot_at(rows[:, 0])
            along, across = along_across(rows[:, 1:3] - slot[:, :2], slot_velocity[:, :2])
            lines.append(f'{kind} - slot along {along}, across {across} um')
        references = bag[f'/{name}/reference']
        references = references[references[:, 0] - t0 >= from_s]
        acceleration = np.diff(references[:, 4:6], axis=0) / np.diff(references[:, 0])[:, None]
        mean = np.stack([np.convolve(acceleration[:, k], np.ones(25) / 25, 'same')
                         for k in range(2)], axis=1)
        jitter = (acceleration - mean)[30:-30]
        lines.append(f'reference acceleration jitter {np.sqrt(np.mean(np.sum(jitter ** 2, 1))):.4f}'
                     ' m/s^2')
        print('    ' + '; '.join(lines))


def start_ticks(folder, name, count):
    """Print ``name``'s first ``count`` formation errors after t = 0 with its gains and /cmd."""
    from mcap_ros2.reader import read_ros2_messages
    from omni_robot.messages import stamp_to_seconds
    origin, errors, gains, commands = None, [], [], []
    topics = ['/formation/trajectory_clock'] + [f'/{name}/{k}' for k in
                                                ('formation_error', 'gains', 'cmd')]
    for path in sorted(glob.glob(os.path.join(folder, 'bag', '*.mcap'))):
        for m in read_ros2_messages(path, topics=topics):
            msg, topic = m.ros_msg, m.channel.topic
            if topic == topics[0]:
                origin = stamp_to_seconds(msg.stamp)
            elif topic.endswith('formation_error'):
                errors.append((m.log_time_ns * 1e-9, msg.data[:3]))
            elif topic.endswith('gains'):
                gains.append((m.log_time_ns * 1e-9, msg.data[1]))  # K_P of the y axis
            else:
                commands.append((stamp_to_seconds(msg.header.stamp), msg.twist.linear.x,
                                 msg.twist.linear.y))
    if origin is None:
        print(f'  {name}: the bag has no trajectory clock')
        return
    print(f'  {name}: t (s), formation error (mm, mm, mrad), K_P,y, newest /cmd (s, m/s, m/s)')
    gains.sort()
    commands.sort()
    for received_s, error in sorted(errors)[:count]:
        kp_y = [f'{k:.3f}' for t, k in gains if t <= received_s][-1:] or ['-']
        command = [f'{c[0] - origin:.3f} {c[1]:.3f} {c[2]:.3f}' for c in commands
                   if c[0] <= received_s][-1:] or ['-']
        print(f'    {received_s - origin:.3f} ' + ' '.join(f'{1e3 * e:.2f}' for e in error)
              + f' {kp_y[0]} {command[0]}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('runs', nargs='+')
    parser.add_argument('--scenario', default=default_scenario_file())
    parser.add_argument('--window', type=float, default=4.0)
    parser.add_argument('--from', dest='from_s', type=float, default=12.0)
    parser.add_argument('--start', type=int, default=0, metavar='N',
                        help="print each follower's first N ticks after t = 0 (needs a bag)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    for folder in args.runs:
        report(folder, scenario, args.window, args.from_s)
        for name in scenario.offsets if args.start else ():
            start_ticks(folder, name, args.start)
    return 0


if __name__ == '__main__':
    sys.exit(main())
