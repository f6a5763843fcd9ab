"""The report from a bag holding bad messages: skipped, counted, and the figures unchanged."""

import math

import pytest
import yaml
from rclpy.serialization import serialize_message
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray, String

from formation_broadcast.bag import BagError, BagWriter
from formation_broadcast.report import make_report
from formation_broadcast.scenario import RUN_INFO_TOPIC as RELATIVE_RUN_INFO

RUN_INFO_TOPIC = '/' + RELATIVE_RUN_INFO
from omni_robot.messages import make_gains_message, make_odometry
from omni_robot.plausibility import GateSettings

RUN_INFO = {'scenario': 'line', 'leader': 'leader',
            'followers': {'follower_1': {'offset': [-1.0, 0.6, 0.0], 'frame': 'leader'}},
            'rate_hz': 50.0, 'steady_from_s': 2.0, 'noise': False}
TYPES = {RUN_INFO_TOPIC: 'std_msgs/msg/String', '/leader/reference': 'nav_msgs/msg/Odometry',
         '/leader/ground_truth': 'nav_msgs/msg/Odometry',
         '/follower_1/ground_truth': 'nav_msgs/msg/Odometry',
         '/leader/gains': 'std_msgs/msg/Float64MultiArray'}


def stamp_of(t):
    stamp = Odometry().header.stamp
    stamp.sec, stamp.nanosec = int(t), int(round(t % 1 * 1e9))
    return stamp


def clean_messages(seconds=6.0):
    """``[(log_time_ns, topic, bytes)]`` of a run: the leader 2 mm behind its reference on
    a line at 0.5 m/s, the follower 3 mm off its slot."""
    messages = [(1, RUN_INFO_TOPIC, serialize_message(String(data=yaml.safe_dump(RUN_INFO))))]
    for k in range(int(seconds * 50)):
        t = 100.0 + 0.02 * k
        x = 0.5 * (t - 100.0)
        log = int(t * 1e9) + 1000
        messages += [
            (log, '/leader/reference', make_odometry(stamp_of(t), 'leader', (x, 0, 0), (0.5, 0, 0))),
            (log, '/leader/ground_truth',
             make_odometry(stamp_of(t), 'leader', (x - 0.002, 0, 0), (0.5, 0, 0))),
            (log, '/follower_1/ground_truth',
             make_odometry(stamp_of(t), 'follower_1', (x - 1.003, 0.6, 0), (0.5, 0, 0)))]
        if k % 25 == 0:
            messages.append((log, '/leader/gains', make_gains_message([3.0] * 3, [1.0] * 3,
                                                                      [0.0] * 3)))
    return [(log, topic, msg if isinstance(msg, bytes) else serialize_message(msg))
            for log, topic, msg in messages]


def bad_messages():
    """One of each kind a forger or a broken node put on the wire, mid-run."""
    log = int(103.0 * 1e9) + 5000
    far = make_odometry(stamp_of(103.0), 'leader', (1e9, 1e9, 0.0), (0, 0, 0))
    nan = make_odometry(stamp_of(103.0), 'follower_1', (math.nan, 0.0, 0.0), (0, 0, 0))
    forged = make_odometry(stamp_of(103.001), 'leader', (70.0, -3.0, 0.0), (0, 0, 0))
    short_gains = Float64MultiArray(data=[1.0, 2.0])
    return [(log, '/leader/reference', serialize_message(far)),
            (log, '/follower_1/ground_truth', serialize_message(nan)),
            (log, '/leader/ground_truth', serialize_message(forged)),
            (log, '/leader/reference', b'\x00\x01\x00\x00garbage'),
            (log, RUN_INFO_TOPIC, serialize_message(String(data='followers: [unclosed'))),
            (log, '/leader/gains', serialize_message(short_gains))]


def write(directory, messages):
    writer = BagWriter(str(directory))
    for topic, type_name in TYPES.items():
        writer.add_topic(topic, type_name, [])
    for log, topic, data in sorted(messages, key=lambda m: m[0]):
        writer.write(topic, data, log, log)
    writer.close()
    return str(directory)


def test_bad_messages_are_skipped_counted_and_change_no_figure(tmp_path):
    clean = make_report(write(tmp_path / 'clean', clean_messages()), str(tmp_path / 'a'))
    dirty = make_report(write(tmp_path / 'dirty', clean_messages() + bad_messages()),
                        str(tmp_path / 'b'))
    assert dirty['skipped_messages'] == {
        '/follower_1/ground_truth': {'non_finite': 1},
        '/formation/run_info': {'bad_run_info': 1},
        '/leader/gains': {'bad_length': 1},
        '/leader/ground_truth': {'implausible_jump': 1},
        '/leader/reference': {'out_of_range': 1, 'undecodable': 1}}
    assert clean['skipped_messages'] == {}
    assert clean['leader']['rms_error_m'] == pytest.approx(0.002, abs=1e-9)
    for key in ('leader', 'followers', 'ticks'):
        assert dirty[key] == clean[key]
    page = (tmp_path / 'b' / 'summary.md').read_text()
    assert '| `/leader/reference` | out_of_range | 1 |' in page
    assert 'Every message of the bag was usable.' in (tmp_path / 'a' / 'summary.md').read_text()


def test_a_bag_with_nothing_usable_is_an_error(tmp_path):
    messages = [m for m in clean_messages() if m[1] != '/follower_1/ground_truth'
                and m[1] != '/leader/ground_truth']
    bag = write(tmp_path / 'bag', messages)
    with pytest.raises(BagError, match='no usable ground_truth message'):
        make_report(bag, str(tmp_path / 'out'))


def test_a_bag_recorded_before_the_body_frame_twist_is_read_as_world_frame(tmp_path):
    from formation_broadcast.bag import read_channels, twist_frames
    from formation_broadcast.bag_states import UsableMessages
    msg = make_odometry(stamp_of(100.0), 'leader', (0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0))
    for marked in (True, False):
        writer = BagWriter(str(tmp_path / str(marked)))
        writer.add_topic('/leader/ground_truth', 'nav_msgs/msg/Odometry', [],
                         extra_metadata={'twist_frame': 'body'} if marked else None)
        writer.close()
        frames = twist_frames(read_channels(str(tmp_path / str(marked))))
        assert frames == {'/leader/ground_truth': 'body' if marked else 'world'}
        usable = UsableMessages(frames, GateSettings(reacquire_count=1))
        (_, _, velocity), = usable.states('/leader/ground_truth', msg, 100.0)
        expected = (1.0, 0.0, 0.0) if marked else (0.0, -1.0, 0.0)
        assert velocity == pytest.approx(expected, abs=1e-12)


def test_gains_messages_of_every_length_decode_to_gains_plant_gain_and_lead(tmp_path):
    from formation_broadcast.report import load_run
    messages = [m for m in clean_messages() if m[1] != '/leader/gains']
    log = int(101.0 * 1e9)
    for offset, msg in enumerate((
            make_gains_message([3.0] * 3, [1.0] * 3, [0.0] * 3),
            make_gains_message([3.0] * 3, [1.0] * 3, [0.0] * 3, [0.8] * 3),
            make_gains_message([3.0] * 3, [1.0] * 3, [0.0] * 3, [0.8] * 3, [0.1, 0.1, 0.0]))):
        messages.append((log + offset, '/leader/gains', serialize_message(msg)))
    _, _, gains, _, _ = load_run(write(tmp_path / 'bag', messages))
    values = [v for _, v in gains['leader']]
    assert values[0] == [3.0] * 3 + [1.0] * 3 + [0.0] * 3 + [1.0] * 3 + [0.0] * 3
    assert values[1][9:] == [0.8] * 3 + [0.0] * 3
    assert values[2][9:] == [0.8] * 3 + [0.1, 0.1, 0.0]
