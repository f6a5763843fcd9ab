"""Figures, metrics and a summary page from a bag alone (``scripts/report.sh BAG OUTDIR``).

Reads the bag's ``/formation/run_info`` (scenario, offsets, rates), the robots'
``/<robot>/ground_truth``, ``/leader/reference`` and ``/<robot>/gains``, and writes:

* ``xy.png`` — paths of all robots with the leader's reference (paper Fig. 9/13);
* ``leader_error.png`` — the leader's x, y, theta tracking error (Fig. 10/14);
* ``formation_error.png`` — each follower's formation error (Fig. 11-12/15-16);
* ``gains.png`` — the gains, identified plant gain and feedforward lead each robot received
  over time;
* ``metrics.json`` — the run script's keys, computed by the same RunMetrics;
* ``summary.md`` — one page embedding the figures.
"""

import argparse
import json
import math
import os
import sys

import matplotlib
import numpy as np
import yaml

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from formation_broadcast.bag import (BagError, read_channels, read_messages,  # noqa: E402
                                     twist_frames)
from formation_broadcast.formation import Offset  # noqa: E402
from formation_broadcast.run_metrics import RunMetrics, interpolate_pose  # noqa: E402
from omni_robot.kinematics import wrap_angle  # noqa: E402
from formation_broadcast.scenario import LEADER, RUN_INFO_TOPIC  # noqa: E402
from formation_broadcast.bag_states import UsableMessages, matches, robot_of  # noqa: E402
from omni_robot.messages import MessageRejected, gains_from_message  # noqa: E402


#: The leader's reference, relative to the formation's namespace.
LEADER_REFERENCE = f'{LEADER}/reference'


def load_run(bag):
    """Decode what the report needs; returns ``(run_info, metrics, gains, bag_span_s, skipped)``.

    A message it cannot use (undecodable, invalid, gated; a run_info that is not the
    monitor's YAML) is skipped and counted in ``skipped`` (``{topic: {reason: count}}``).

    Raises
    ------
    BagError
        When no run_info or no usable ground truth is left.
    """
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64MultiArray, String
    usable = UsableMessages(twist_frames(read_channels(bag)))
    info, states, gains = None, [], {}
    first = last = None
    for topic, _, log_time, _, data in read_messages(bag):
        first = log_time if first is None else first
        last = log_time
        if matches(topic, RUN_INFO_TOPIC):
            msg = usable.decode(topic, data, String)
            parsed = None if msg is None else usable.run_info(topic, msg.data)
            info = info or parsed  # the monitor's, published once at the start
        elif topic.endswith('/ground_truth') or matches(topic, LEADER_REFERENCE):
            msg = usable.decode(topic, data, Odometry)
            if msg is not None:
                states += [(topic, *s) for s in usable.states(topic, msg, log_time * 1e-9)]
        elif topic.endswith('/gains'):
            msg = usable.decode(topic, data, Float64MultiArray)
            try:
                if msg is not None:
                    blocks = gains_from_message(msg, max_gain=math.inf, max_kd=math.inf)
                    gains.setdefault(robot_of(topic), []).append(
                        (log_time * 1e-9, np.concatenate(blocks).tolist()))
            except MessageRejected as error:
                usable.skip(topic, error.reason)
    if info is None:
        raise BagError(f'{bag}: no usable {RUN_INFO_TOPIC} message (was the monitor running?)')
    for wanted in ('/ground_truth', '/' + LEADER_REFERENCE):
        if not any(topic.endswith(wanted) for topic, *_ in states):
            raise BagError(f'{bag}: no usable {wanted.lstrip("/")} message '
                           f'(skipped: {usable.summary()})')
    offsets = {name: Offset(*f['offset'], frame=f['frame'])
               for name, f in info['followers'].items()}
    metrics = RunMetrics(info['leader'], offsets, info['rate_hz'], info['steady_from_s'])
    for topic, stamp, pose, velocity in states:
        if matches(topic, LEADER_REFERENCE):
            metrics.add_reference(stamp, pose, velocity)
        else:
            metrics.add_ground_truth(robot_of(topic), stamp, pose, velocity)
    span = 0.0 if first is None else (last - first) * 1e-9
    return info, metrics, gains, span, usable.summary()


def _save(figure, path):
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_paths(metrics, path):
    """XY paths of every robot and the leader's reference."""
    figure, axes = plt.subplots(figsize=(6, 6))
    _, reference, _ = metrics.reference.arrays()
    axes.plot(reference[:, 0], reference[:, 1], 'k--', lw=1, label='leader reference')
    for name, series in metrics.truth.items():
        _, pose, _ = series.arrays()
        if len(pose):
            axes.plot(pose[:, 0], pose[:, 1], lw=1.2, label=name)
            axes.plot(pose[0, 0], pose[0, 1], 'o', ms=4, color=axes.lines[-1].get_color())
    axes.set(xlabel='x (m)', ylabel='y (m)', title='Paths (ground truth)', aspect='equal')
    axes.legend(fontsize=8)
    _save(figure, path)


def plot_leader_error(metrics, path):
    """Leader x, y, theta error against its reference over time."""
    ref_t, ref_pose, ref_vel = metrics.reference.arrays()
    t, pose, _ = metrics.truth[metrics.leader].arrays()
    keep = (t >= ref_t[0]) & (t <= ref_t[-1])
    t, pose = t[keep], pose[keep]
    reference = interpolate_pose(ref_t, ref_pose, t)
    error = pose - reference
    error[:, 2] = wrap_angle(error[:, 2])
    figure, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for k, (label, unit) in enumerate((('x error', 'm'), ('y error', 'm'), ('θ error', 'rad'))):
        axes[k].plot(t - ref_t[0], error[:, k], lw=1)
        axes[k].set_ylabel(f'{label} ({unit})')
        axes[k].grid(alpha=0.3)
    axes[0].set_title('Leader tracking error')
    axes[-1].set_xlabel('time (s)')
    _save(figure, path)


def plot_formation_error(metrics, path):
    """Each follower's position formation error over time."""
    figure, axes = plt.subplots(figsize=(7, 3.5))
    for name in metrics.offsets:
        t, error = metrics.follower_error(name)
        axes.plot(t, error, lw=1, label=name)
    axes.set(xlabel='time (s)', ylabel='|formation error| (m)', yscale='log',
             title='Follower formation error (ground truth)')
    axes.grid(alpha=0.3, which='both')
    axes.legend(fontsize=8)
    _save(figure, path)


#: The panels of the gains figure: (label, index of the x value in the 15 decoded values).
GAIN_PANELS = (('K_P', 0), ('K_I', 3), ('K_D', 6), ('plant gain', 9), ('lead (s)', 12))


def plot_gains(gains, path):
    """K_P, K_I, K_D, the plant gain and the feedforward lead (x axis; y dotted) each robot
    received over time (a 9-value message: plant gain 1, lead 0)."""
    figure, axes = plt.subplots(len(GAIN_PANELS), 1, figsize=(7, 8), sharex=True)
    start = min((g[0][0] for g in gains.values() if g), default=0.0)
    for robot, series in sorted(gains.items()):
        t = np.array([s[0] for s in series]) - start
        values = np.array([s[1] for s in series])
        for axis, (name, index) in zip(axes, GAIN_PANELS):
            line, = axis.plot(t, values[:, index], lw=1, label=f'{robot} x')
            axis.plot(t, values[:, index + 1], lw=1, ls=':', color=line.get_color(),
                      label=f'{robot} y')
            axis.set_ylabel(name)
    plant = axes[[name for name, _ in GAIN_PANELS].index('plant gain')]
    low, high = plant.get_ylim()  # a plant gain of 1 +- 1e-6 is 1, not an offset axis
    plant.set_ylim(min(low, 0.95), max(high, 1.05))
    if gains:
        axes[0].legend(fontsize=6, ncol=3)
    else:
        axes[0].text(0.5, 0.5, 'no /<robot>/gains in this bag (tuner off)', ha='center',
                     transform=axes[0].transAxes)
    axes[0].set_title('Gains, plant gain and lead received by each robot')
    axes[-1].set_xlabel('time (s)')
    _save(figure, path)


def summary_page(info, metrics_dict, bag):
    """Markdown summary embedding the figures."""
    leader = metrics_dict['leader']
    lines = [f"# Run report: {info['scenario']}", '', f'Bag: `{bag}`', '',
             '| robot | settling (s) | RMS error (mm) | max error (mm) | missed ticks |',
             '|---|---|---|---|---|']

    def fmt(value, scale=1.0):
        return 'never' if value is None else f'{value * scale:.3g}'

    ticks = metrics_dict['ticks']
    lines.append(f"| leader | {fmt(leader['settling_time_s'])} | {fmt(leader['rms_error_m'], 1e3)}"
                 f" | {fmt(leader['max_error_m'], 1e3)} | {ticks['leader']['missed']}/"
                 f"{ticks['leader']['expected']} |")
    for name, f in metrics_dict['followers'].items():
        lines.append(f"| {name} | {fmt(f['settling_time_s'])} | "
                     f"{fmt(f['rms_formation_error_m'], 1e3)} | "
                     f"{fmt(f['max_formation_error_m'], 1e3)} | {ticks[name]['missed']}/"
                     f"{ticks[name]['expected']} |")
    lines += ['', f"RMS and max over t ≥ {metrics_dict['steady_from_s']:g} s; settling = error "
              'below 5 cm for good.', '', '![paths](xy.png)', '', '![leader error](leader_error.png)',
              '', '![formation error](formation_error.png)', '', '![gains](gains.png)', '']
    return '\n'.join(lines + skipped_lines(metrics_dict.get('skipped_messages', {})))


def skipped_lines(skipped):
    """Markdown table of the messages the report could not use (none: one sentence)."""
    if not skipped:
        return ['Every message of the bag was usable.', '']
    lines = ['## Skipped messages', '',
             'Recorded but not used (undecodable, invalid, or refused by the plausibility '
             'gate as the nodes refuse them):', '', '| topic | reason | messages |', '|---|---|---|']
    lines += [f'| `{topic}` | {reason} | {count} |'
              for topic, reasons in skipped.items() for reason, count in reasons.items()]
    return lines + ['']


def make_report(bag, out_dir):
    """Write figures, metrics.json and summary.md for ``bag`` into ``out_dir``; return metrics."""
    info, metrics, gains, span, skipped = load_run(bag)
    os.makedirs(out_dir, exist_ok=True)
    result = metrics.compute(info['scenario'], span, info.get('noise', False))
    result['skipped_messages'] = skipped
    with open(os.path.join(out_dir, 'metrics.json'), 'w', encoding='utf-8') as stream:
        json.dump(result, stream, indent=2)
    plot_paths(metrics, os.path.join(out_dir, 'xy.png'))
    plot_leader_error(metrics, os.path.join(out_dir, 'leader_error.png'))
    plot_formation_error(metrics, os.path.join(out_dir, 'formation_error.png'))
    plot_gains(gains, os.path.join(out_dir, 'gains.png'))
    with open(os.path.join(out_dir, 'summary.md'), 'w', encoding='utf-8') as stream:
        stream.write(summary_page(info, result, bag))
    return result


def main(argv=None):
    """Entry point of ``scripts/report.sh``."""
    parser = argparse.ArgumentParser(prog='report', description=__doc__.split('\n')[0])
    parser.add_argument('bag', help='bag directory or .mcap file')
    parser.add_argument('out_dir', help='folder for the figures, metrics.json and summary.md')
    args = parser.parse_args(argv)
    try:
        make_report(args.bag, args.out_dir)
    except (BagError, OSError) as error:
        print(f'report: {error}', file=sys.stderr)
        return 2
    print(f'report: wrote {args.out_dir}/summary.md, metrics.json and 4 figures')
    return 0


if __name__ == '__main__':
    sys.exit(main())
