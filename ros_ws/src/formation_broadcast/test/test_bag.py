"""The rosbag2-compatible MCAP layer: schema text, round trip, metadata, recovery."""

import os

import numpy as np
import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from formation_broadcast.bag import (SEPARATOR, BagError, BagWriter, message_definition,
                                     qos_profile_dict, read_channels, read_messages, recover)
from nav_msgs.msg import Odometry
from omni_robot.messages import make_odometry
from std_msgs.msg import String


def msg_text(package, name):
    path = os.path.join(get_package_share_directory(package), 'msg', f'{name}.msg')
    with open(path, encoding='utf-8') as stream:
        return stream.read()


def section(package, name):
    return '\n' + SEPARATOR + '\n' + f'MSG: {package}/{name}\n' + msg_text(package, name)


def test_schema_without_dependencies_is_the_msg_text():
    assert message_definition('std_msgs/msg/String') == msg_text('std_msgs', 'String')


def test_schema_of_twist_stamped_lists_dependencies_depth_first_sorted():
    expected = (msg_text('geometry_msgs', 'TwistStamped')
                + section('geometry_msgs', 'Twist') + section('geometry_msgs', 'Vector3')
                + section('std_msgs', 'Header') + section('builtin_interfaces', 'Time'))
    assert message_definition('geometry_msgs/msg/TwistStamped') == expected
    assert len(SEPARATOR) == 80 and set(SEPARATOR) == {'='}


def test_schema_of_odometry_names_each_dependency_once():
    text = message_definition('nav_msgs/msg/Odometry')
    names = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == ['geometry_msgs/PoseWithCovariance', 'geometry_msgs/Pose',
                     'geometry_msgs/Point', 'geometry_msgs/Quaternion',
                     'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Twist',
                     'geometry_msgs/Vector3', 'std_msgs/Header', 'builtin_interfaces/Time']
    assert '/msg/' not in ''.join(names)


def test_missing_definition_is_named():
    with pytest.raises(BagError, match='no .msg definition for std_msgs/msg/Nope'):
        message_definition('std_msgs/msg/Nope')


QOS = qos_profile_dict('keep_last', 10, 'best_effort', 'volatile')


FAKE_HASH = 'RIHS01_' + '0' * 64


def write_bag(directory, count=120, chunk_size=1024 * 1024, max_chunk_age_ns=10**9,
              type_hash=FAKE_HASH):
    writer = BagWriter(str(directory), chunk_size=chunk_size, max_chunk_age_ns=max_chunk_age_ns)
    writer.add_topic('/formation/odom', 'nav_msgs/msg/Odometry', [QOS, QOS], type_hash)
    writer.add_topic('/note', 'std_msgs/msg/String', [])
    sent = []
    for k in range(count):
        stamp = Odometry().header.stamp
        stamp.sec, stamp.nanosec = 100 + k // 50, (k % 50) * 20_000_000
        msg = make_odometry(stamp, 'leader', (0.01 * k, -0.02 * k, 0.001 * k), (k, 0, 0.5))
        t = 100 * 10**9 + k * 20_000_000
        writer.write('/formation/odom', serialize_message(msg), t + 1000, t)
        sent.append(msg)
    writer.write('/note', serialize_message(String(data='done')), t + 2000, t + 2000)
    writer.close()
    return writer, sent


def test_round_trip_is_field_equal_with_an_independent_decoder(tmp_path):
    _, sent = write_bag(tmp_path / 'bag')
    with open(tmp_path / 'bag' / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        decoded = [(c.topic, m, d) for _, c, m, d in reader.iter_decoded_messages()]
    odom = [(m, d) for topic, m, d in decoded if topic == '/formation/odom']
    assert len(odom) == len(sent) == 120
    for (message, got), want in zip(odom, sent):
        assert got.child_frame_id == 'leader' and got.header.frame_id == 'world'
        assert got.pose.pose.position.x == want.pose.pose.position.x
        assert got.pose.pose.orientation.z == want.pose.pose.orientation.z
        assert got.twist.twist.linear.x == want.twist.twist.linear.x
        assert message.publish_time + 1000 == message.log_time and message.sequence == 0
        assert list(got.pose.covariance) == list(want.pose.covariance)
    assert decoded[-1][2].data == 'done'


def test_channels_schemas_statistics_and_metadata(tmp_path):
    writer, _ = write_bag(tmp_path / 'bag')
    with open(tmp_path / 'bag' / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    channels = {c.topic: c for c in summary.channels.values()}
    odom = channels['/formation/odom']
    assert odom.message_encoding == 'cdr'
    assert summary.schemas[odom.schema_id].name == 'nav_msgs/msg/Odometry'
    assert summary.schemas[odom.schema_id].encoding == 'ros2msg'
    assert yaml.safe_load(odom.metadata['offered_qos_profiles']) == [QOS, QOS]
    assert odom.metadata['topic_type_hash'] == 'RIHS01_' + '0' * 64
    assert channels['/note'].metadata['offered_qos_profiles'] == ''
    assert summary.statistics.message_count == 121 and summary.chunk_indexes
    on_disk = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert yaml.safe_load(metadata['rosbag2']['serialized_metadata']) == on_disk
    info = on_disk['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 121 and info['relative_file_paths'] == ['bag_0.mcap']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {'/formation/odom': 120, '/note': 1}
    assert info['duration']['nanoseconds'] == writer.last_ns - writer.first_ns
    assert info['starting_time']['nanoseconds_since_epoch'] == 100 * 10**9 + 1000


def test_chunks_are_bounded_by_age(tmp_path):
    write_bag(tmp_path / 'bag', count=200, max_chunk_age_ns=500_000_000)
    with open(tmp_path / 'bag' / 'bag_0.mcap', 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    spans = [c.message_end_time - c.message_start_time for c in chunks]
    assert len(chunks) >= 7 and max(spans) <= 500_000_000


def test_truncated_file_is_recovered_to_its_complete_chunks(tmp_path):
    write_bag(tmp_path / 'bag', count=300, max_chunk_age_ns=400_000_000)
    path = tmp_path / 'bag' / 'bag_0.mcap'
    with open(path, 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    cut_chunk = chunks[len(chunks) // 2]
    cut = cut_chunk.chunk_start_offset + cut_chunk.chunk_length // 2  # mid-chunk
    truncated = tmp_path / 'cut' / 'cut_0.mcap'
    truncated.parent.mkdir()
    truncated.write_bytes(path.read_bytes()[:cut])
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        complete = sum(1 for _, _, m in reader.iter_messages()
                       if m.log_time < cut_chunk.message_start_time)
    saved, skipped = recover(str(truncated.parent), str(tmp_path / 'recovered'))
    assert saved == complete and 0 < saved < 300 and skipped == 0
    messages = list(read_messages(str(tmp_path / 'recovered')))
    assert len(messages) == saved
    assert [m[2] for m in messages] == sorted(m[2] for m in messages)
    assert read_channels(str(tmp_path / 'recovered'))['/formation/odom'][0] == \
        'nav_msgs/msg/Odometry'


def test_writer_errors(tmp_path):
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    with pytest.raises(BagError, match='exists and is not empty'):
        BagWriter(str(tmp_path / 'full'))
    with pytest.raises(BagError, match="compression must be 'none' or 'zstd'"):
        BagWriter(str(tmp_path / 'b'), compression='lz5')
    with pytest.raises(BagError, match='cannot write bag /proc/nope'):
        BagWriter('/proc/nope/bag')


def test_zstd_bag_reads_back(tmp_path):
    writer = BagWriter(str(tmp_path / 'z'), compression='zstd')
    writer.add_topic('/note', 'std_msgs/msg/String', [])
    for k in range(50):
        writer.write('/note', serialize_message(String(data=f'm{k}')), k + 1, k + 1)
    writer.close()
    assert len(list(read_messages(str(tmp_path / 'z')))) == 50
    info = yaml.safe_load((tmp_path / 'z' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['compression_format'] == 'zstd'
    np.testing.assert_equal(info['rosbag2_bagfile_information']['message_count'], 50)


def test_rosbags_reads_the_bag_directory(tmp_path):
    from pathlib import Path
    from rosbags.highlevel import AnyReader
    # rosbags checks a stored type hash against its own; '' means unknown, as rosbag2 allows.
    _, sent = write_bag(tmp_path / 'bag', type_hash='')
    with AnyReader([Path(tmp_path / 'bag')]) as reader:
        assert reader.message_count == 121
        assert {c.topic: c.msgtype for c in reader.connections} == {
            '/formation/odom': 'nav_msgs/msg/Odometry', '/note': 'std_msgs/msg/String'}
        odom = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                if c.topic == '/formation/odom']
    assert [m.pose.pose.position.x for m in odom] == [m.pose.pose.position.x for m in sent]


def test_rosbags_refuses_a_wrong_type_hash(tmp_path):
    from pathlib import Path
    from rosbags.highlevel import AnyReader, AnyReaderError
    write_bag(tmp_path / 'bag')
    with pytest.raises(AnyReaderError, match='hash mismatch'):
        with AnyReader([Path(tmp_path / 'bag')]) as reader:
            list(reader.messages())
