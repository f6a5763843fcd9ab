"""Recorder and replayer nodes in executors; a recorder killed with SIGKILL loses about 1 s."""

import os
import signal
import subprocess
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import String
import yaml

from formation_broadcast.bag import read_messages, recover
from formation_broadcast.recorder_node import RecorderNode
from formation_broadcast.replayer_node import ReplayerNode

pytestmark = pytest.mark.ros


def spin_for(executor, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.005)


def test_recorder_records_a_discovered_topic_and_the_replayer_plays_it_back(
        ros_context, tmp_path, spin):
    peer = Node('talker', context=ros_context)
    talker = peer.create_publisher(String, '/chatter', qos_profile_sensor_data)
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'bag')),
        Parameter('discovery_period', value=0.1)])
    executor = SingleThreadedExecutor(context=ros_context)
    sent = 0
    try:
        executor.add_node(peer)
        executor.add_node(recorder)
        assert spin(executor, lambda: '/chatter' in recorder.subscriptions_, 5.0)
        spin_for(executor, 0.3)  # let the new subscription match the talker
        for k in range(100):
            talker.publish(String(data=f'msg {k}'))
            sent += 1
            executor.spin_once(timeout_sec=0.005)
        assert spin(executor, lambda: recorder.writer.counts.get('/chatter', 0) == 100, 3.0)
    finally:
        executor.shutdown()
        recorder.on_shutdown()
        recorder.destroy_node()
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['rosbag2_bagfile_information']['topics_with_message_count']}
    assert counts['/chatter'] == 100
    profiles = [t['topic_metadata']['offered_qos_profiles']
                for t in info['rosbag2_bagfile_information']['topics_with_message_count']
                if t['topic_metadata']['name'] == '/chatter'][0]
    assert profiles[0]['reliability'] == 'best_effort'

    received = []
    best_effort = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
    peer.create_subscription(String, '/chatter', lambda m: received.append(m.data), best_effort)
    replayer = ReplayerNode(context=ros_context, parameter_overrides=[
        Parameter('bag', value=str(tmp_path / 'bag'))])
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(peer)
        executor.add_node(replayer)
        # The replayer starts at once: give discovery a moment by waiting for the match.
        assert spin(executor, lambda: replayer.publishers_['/chatter'].get_subscription_count()
                    > 0, 5.0)
        replayer.rewind()
        received.clear()
        assert spin(executor, lambda: replayer.done and len(received) == 100, 10.0)
    finally:
        executor.shutdown()
        replayer.destroy_node()
        peer.destroy_node()
    assert received == [f'msg {k}' for k in range(100)]


def installed(name):
    prefix = os.environ['COLCON_PREFIX_PATH'].split(':')[0]
    return os.path.join(prefix, 'formation_broadcast', 'lib', 'formation_broadcast', name)


def test_unwritable_output_exits_non_zero_with_a_clear_error():
    done = subprocess.run([installed('recorder'), '--ros-args', '-p', 'output:=/proc/no/bag'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert 'cannot write bag /proc/no/bag' in done.stderr


@pytest.mark.slow
def test_sigkilled_recorder_loses_at_most_about_one_second(ros_context, tmp_path, spin):
    bag = tmp_path / 'bag'
    process = subprocess.Popen([installed('recorder'), '--ros-args', '-p', f'output:={bag}',
                                '-p', 'expected_topics:=["/chatter std_msgs/msg/String"]',
                                '-p', 'topics:=["/chatter"]'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    peer = Node('talker', context=ros_context)
    talker = peer.create_publisher(String, '/chatter', qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(peer)
    try:
        assert spin(executor, lambda: talker.get_subscription_count() > 0, 20.0)
        spin_for(executor, 0.5)
        published = 0
        start = time.monotonic()
        while time.monotonic() - start < 4.0:  # 50 Hz for 4 s
            talker.publish(String(data=str(published)))
            published += 1
            spin_for(executor, 0.02)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
        executor.shutdown()
        peer.destroy_node()
    saved, skipped = recover(str(bag), str(tmp_path / 'recovered'))
    data = [int(m[4][8:].rstrip(b'\x00').decode()) for m in read_messages(str(tmp_path / 'recovered'))]
    assert saved == len(data) > 0 and skipped == 0
    lost = published - saved
    assert lost <= 1.2 * 50  # at most ~1 s of 50 Hz data (the open chunk) plus a message
    assert data == sorted(data)


def test_replayer_exits_0_at_the_end_of_the_bag(tmp_path):
    from rclpy.serialization import serialize_message
    from formation_broadcast.bag import BagWriter
    writer = BagWriter(str(tmp_path / 'bag'))
    writer.add_topic('/chatter', 'std_msgs/msg/String', [])
    for k in range(50):
        t = 10**9 + k * 20_000_000  # 1 s of bag
        writer.write('/chatter', serialize_message(String(data=f'msg {k}')), t, t)
    writer.close()
    done = subprocess.run([installed('replayer'), '--ros-args', '-p', f'bag:={tmp_path / "bag"}',
                           '-p', 'rate:=4.0', '-p', 'use_sim_time:=true', '-p', 'clock:=true'],
                          capture_output=True, text=True, timeout=60)
    # use_sim_time with its own /clock: paced on a steady clock, it does not wait for itself.
    assert done.returncode == 0, done.stderr
    assert 'played 50 messages; done' in done.stderr


@pytest.mark.parametrize('parameter, says', [
    ('expected_topics:=["/x"]', "expected_topics entry '/x' is not 'TOPIC TYPE'"),
    ('exclude_regex:=(', 'exclude_regex \'(\': missing ), unterminated subpattern'),
])
def test_recorder_refuses_a_bad_configuration_before_opening_a_bag(tmp_path, parameter, says):
    done = subprocess.run([installed('recorder'), '--ros-args', '-p',
                           f'output:={tmp_path / "bag"}', '-p', parameter],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert says in done.stderr and 'Traceback' not in done.stderr
    assert not (tmp_path / 'bag').exists()
