"""Invariants of a formation run checked from its bag alone (used by the chaos run).

Each check returns a :class:`Check` (name, passed, details). The bag is read
once by :func:`load_bag` into plain arrays; the checks themselves are pure
numpy on those arrays, so they are tested on synthetic data.

* ``finite``: no NaN or infinity in any float of any recorded message;
* ``speed``: no robot faster (ground truth, finite differences) than its
  wheels allow, and no applied wheel speed above its limit;
* ``recovery``: after each fault, every follower back within ``bound_m`` of its
  slot (on the leader of the moment, from ``/formation/handover``) and the
  leading robot within ``bound_m`` of its reference, within the fault's time limit;
* ``complete``: the messages in the file match its metadata.yaml counts, and the
  bag holds every ground-truth message each robot says (on ``/diagnostics``) it
  published between its first and last report;
* ``ticking``: no living robot's ground truth has a gap longer than ``max_gap_s``
  (its control loop never stalled, whatever else died).
"""

from dataclasses import dataclass, field
import itertools
import math
import os
import re

import numpy as np
import yaml

from formation_broadcast.bag import read_channels, read_messages, twist_frames
from formation_broadcast.bag_states import UsableMessages, matches, robot_of
from formation_broadcast.formation import Offset, follower_reference, formation_error
from formation_broadcast.run_metrics import interpolate_pose
from formation_broadcast.scenario import HANDOVER_TOPIC, LEADER, RUN_INFO_TOPIC
from omni_robot.kinematics import OmniGeometry, velocity_from_wheel_speeds

HANDOVER_LINE = re.compile(r'new leader: (\S+) -> (\S+) \(.*\) at ([0-9.]+) s')


@dataclass
class Check:
    """Result of one invariant."""

    name: str
    passed: bool
    details: dict = field(default_factory=dict)


@dataclass
class Series:
    """Stamped samples of one topic: ``times`` (s), ``values`` (n, k)."""

    times: np.ndarray
    values: np.ndarray


def max_body_speed(wheel_radius, half_length, max_wheel_speed):
    """Largest linear speed (m/s) the four wheels can give (eq. 13 over the speed box's corners)."""
    geometry = OmniGeometry(wheel_radius=wheel_radius, half_length=half_length)
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=4))) * max_wheel_speed
    return max(float(np.hypot(*velocity_from_wheel_speeds(0.0, w, geometry)[:2]))
               for w in corners)


def _floats(value):
    """Every float inside a decoded message (recursively)."""
    if isinstance(value, float):
        yield value
    elif isinstance(value, (list, tuple)) or type(value).__name__ == 'ndarray':
        for item in value:
            yield from _floats(item)
    elif hasattr(value, 'get_fields_and_field_types'):
        for name in value.get_fields_and_field_types():
            yield from _floats(getattr(value, name))


def check_finite(non_finite_by_topic):
    """``finite`` from the count of non-finite floats per topic."""
    bad = {t: n for t, n in non_finite_by_topic.items() if n}
    return Check('finite', not bad, {'topics_with_non_finite': bad,
                                     'topics_checked': len(non_finite_by_topic)})


def check_speed(truth, wheels, limits):
    """``speed``: finite-difference ground-truth speed and applied wheel speeds vs limits.

    Parameters
    ----------
    truth : dict of str to Series
        Ground-truth ``(x, y, theta)`` per robot.
    wheels : dict of str to Series
        Applied wheel speeds (rad/s) per robot.
    limits : dict of str to (float, float)
        ``(max body speed m/s, max wheel speed rad/s)`` per robot.
    """
    details, passed = {}, True
    for robot, series in truth.items():
        body_limit, wheel_limit = limits[robot]
        dt = np.diff(series.times)
        step = np.hypot(*np.diff(series.values[:, :2], axis=0).T)
        speed = step[dt > 0] / dt[dt > 0]
        top = float(speed.max()) if speed.size else 0.0
        wheel_top = float(np.abs(wheels[robot].values).max()) if robot in wheels else 0.0
        # 2 % for stamp rounding between ticks; the wheels are exact.
        ok = top <= 1.02 * body_limit and wheel_top <= wheel_limit + 1e-9
        passed &= ok
        details[robot] = {'max_speed_m_s': top, 'limit_m_s': body_limit,
                          'max_wheel_speed_rad_s': wheel_top, 'wheel_limit_rad_s': wheel_limit}
    return Check('speed', passed, details)


def leader_timeline(changes, original=LEADER):
    """``[(time_s, leader)]`` from ``/formation/handover`` lines, starting with the original."""
    timeline = [(-math.inf, original)]
    for time_s, leader in sorted(changes):
        if leader != timeline[-1][1]:
            timeline.append((time_s, leader))
    return timeline


def leader_at(timeline, t):
    """The leader at time ``t``."""
    return [name for start, name in timeline if start <= t][-1]


def slot_errors(truth, references, offsets, timeline, times):
    """Error (m) of every robot at ``times``: followers to their slot on the leader of the
    moment, the leader of the moment to its own reference. NaN outside the robot's own
    samples (a dead robot is not judged); infinite where its goal is unknown (a follower
    whose leader is dead has no slot: it is not in formation)."""
    errors = {}
    for robot, series in truth.items():
        inside = (times >= series.times[0]) & (times <= series.times[-1])
        error = np.where(inside, np.inf, np.nan)
        pose = interpolate_pose(series.times, series.values, times)
        for k in np.flatnonzero(inside):
            leader = leader_at(timeline, times[k])
            if robot == leader:
                target = references.get(robot)
                if target is None or not target.times[0] <= times[k] <= target.times[-1]:
                    continue
                goal = interpolate_pose(target.times, target.values, times[k:k + 1])[0]
            elif robot in offsets and leader in truth and \
                    truth[leader].times[0] <= times[k] <= truth[leader].times[-1]:
                leader_pose = interpolate_pose(truth[leader].times, truth[leader].values,
                                               times[k:k + 1])[0]
                goal, _ = follower_reference(leader_pose, np.zeros(3), offsets[robot])
            else:
                continue
            e = formation_error(pose[k], goal)
            error[k] = math.hypot(e[0], e[1])
        errors[robot] = error
    return errors


def recovery_time(times, errors, start_s, bound_m, hold_s=1.0):
    """Seconds from ``start_s`` until every defined error stays below ``bound_m`` for ``hold_s``,
    or None if it never does."""
    after = times >= start_s
    stacked = np.vstack(list(errors.values()))
    worst = np.max(np.where(np.isnan(stacked), -np.inf, stacked), axis=0)
    good = after & (worst < bound_m)
    step = np.median(np.diff(times))
    needed = int(round(hold_s / step))
    run = 0
    for k in np.flatnonzero(after):
        run = run + 1 if good[k] else 0
        if run >= needed:
            return float(times[k - needed + 1] - start_s)
    return None


def check_recovery(faults, times, errors, bound_m):
    """``recovery``: every fault ``(time_s, node, limit_s)`` recovered within its limit."""
    results, passed = [], True
    for time_s, node, limit_s in faults:
        recovered = recovery_time(times, errors, time_s, bound_m)
        ok = recovered is not None and recovered <= limit_s
        passed &= ok
        results.append({'node': node, 'at_s': time_s, 'recovered_after_s': recovered,
                        'limit_s': limit_s, 'passed': ok})
    return Check('recovery', passed, {'bound_m': bound_m, 'faults': results})


def check_ticking(truth, end_times, max_gap_s=0.5):
    """``ticking``: the largest ground-truth gap of each robot (until it died) <= ``max_gap_s``."""
    gaps = {}
    for robot, series in truth.items():
        times = series.times[series.times <= end_times.get(robot, math.inf)]
        gaps[robot] = float(np.diff(times).max()) if times.size > 1 else math.inf
    return Check('ticking', all(g <= max_gap_s for g in gaps.values()),
                 {'largest_gap_s': gaps, 'max_gap_s': max_gap_s})


def check_complete(message_counts, metadata_counts, truth, published, max_loss=0.005):
    """``complete``: messages read == metadata.yaml counts, and per robot the ground-truth
    messages recorded between its first and last ``/diagnostics`` report == the increase of
    its ``published`` count (``published``: robot -> [(stamp_s, count)]), within ``max_loss``."""
    details = {}
    counts_match = message_counts == metadata_counts
    passed = counts_match
    for robot, series in truth.items():
        reports = published.get(robot, [])
        entry = {}
        if len(reports) >= 2:
            (first_s, first), (last_s, last) = reports[0], reports[-1]
            recorded = int(np.sum((series.times > first_s) & (series.times <= last_s)))
            entry.update({'published': last - first, 'recorded': recorded})
            passed &= recorded >= (1.0 - max_loss) * (last - first)
        else:
            passed = False
        details[robot] = entry
    return Check('complete', bool(passed), {'counts_match_metadata': counts_match,
                                            'messages': sum(message_counts.values()),
                                            'max_loss': max_loss, 'robots': details})


@dataclass
class BagData:
    """What the checks need from a bag."""

    run_info: dict
    truth: dict
    wheels: dict
    references: dict
    gains: dict
    published: dict
    changes: list
    non_finite: dict
    message_counts: dict
    metadata_counts: dict
    skipped: dict


def _stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def load_bag(path):
    """Decode a formation bag into :class:`BagData` (every message is checked for finiteness).

    Ground truth and references go through :class:`UsableMessages` (validated and gated, as
    the nodes take them); what cannot be used is counted in ``skipped``.
    """
    from formation_broadcast.recorder_node import message_class
    channels = read_channels(path)
    classes = {t: message_class(schema) for t, (schema, _) in channels.items()}
    usable = UsableMessages(twist_frames(channels))
    rows = {}
    non_finite = {t: 0 for t in channels}
    counts = {t: 0 for t in channels}
    info, changes, published = {}, [], {}
    for topic, _, log_time, _, data in read_messages(path):
        counts[topic] += 1
        msg = usable.decode(topic, data, classes[topic])
        if msg is None:
            continue
        non_finite[topic] += sum(not math.isfinite(v) for v in _floats(msg))
        kind = topic.rsplit('/', 1)[-1]
        robot = robot_of(topic) if topic.count('/') >= 2 else ''
        if matches(topic, RUN_INFO_TOPIC):
            parsed = usable.run_info(topic, msg.data)
            info = info or parsed or {}  # the monitor's, published once at the start
        elif matches(topic, 'diagnostics'):
            for status in msg.status:
                if status.name.endswith(': robot'):
                    values = {kv.key: kv.value for kv in status.values}
                    try:
                        count = int(values['published'])
                    except (KeyError, ValueError):
                        usable.skip(topic, 'bad_diagnostics')
                        continue
                    published.setdefault(status.hardware_id, []).append((_stamp(msg), count))
        elif matches(topic, HANDOVER_TOPIC):
            match = HANDOVER_LINE.search(msg.data)
            if match:
                changes.append((float(match.group(3)), match.group(2)))
        elif kind in ('ground_truth', 'reference'):
            rows.setdefault((kind, robot), []).extend(
                [stamp, *pose] for stamp, pose, _ in usable.states(topic, msg, log_time * 1e-9))
        elif kind == 'gains':  # no header: the receive time
            rows.setdefault((kind, robot), []).append([log_time * 1e-9])
        elif kind == 'wheel_speeds':
            rows.setdefault((kind, robot), []).append([_stamp(msg)] + list(msg.velocity))

    def series(kind):
        out = {}
        for (k, robot), values in rows.items():
            if k == kind:
                array = np.array(sorted(values))
                out[robot] = Series(array[:, 0], array[:, 1:])
        return out
    with open(os.path.join(path, 'metadata.yaml'), encoding='utf-8') as stream:
        metadata = yaml.safe_load(stream)['rosbag2_bagfile_information']
    metadata_counts = {t['topic_metadata']['name']: t['message_count']
                       for t in metadata['topics_with_message_count']}
    return BagData(info, series('ground_truth'), series('wheel_speeds'), series('reference'),
                   series('gains'), published, changes, non_finite, counts, metadata_counts,
                   usable.summary())


def offsets_of(run_info):
    """``{follower: Offset}`` from a run_info mapping."""
    return {name: Offset(*f['offset'], frame=f['frame'])
            for name, f in run_info['followers'].items()}
