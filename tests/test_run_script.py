"""The run script itself: a short run writes its metrics and leaves no process behind."""

import json
import os
import signal
import subprocess
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, 'scripts', 'run_formation.sh')


def pids_of(out):
    with open(os.path.join(out, 'pids.tsv'), encoding='utf-8') as stream:
        return {node: int(pid) for node, pid in (line.split() for line in stream)}


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_short_run_writes_metrics_and_leaves_no_process(tmp_path):
    out = str(tmp_path / 'run')
    done = subprocess.run([SCRIPT, '--scenario', 'circle', '--duration', '12', '--out', out],
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert 'leader' in done.stdout and 'follower_2' in done.stdout
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        metrics = json.load(stream)
    assert set(metrics) >= {'scenario', 'duration_s', 'noise', 'leader', 'followers', 'ticks'}
    assert metrics['scenario'] == 'circle' and metrics['noise'] is False
    assert metrics['leader']['settling_time_s'] < 4.0
    assert set(metrics['followers']) == {'follower_1', 'follower_2'}
    assert set(metrics['ticks']) == {'leader', 'follower_1', 'follower_2'}
    pids = pids_of(out)
    assert len(pids) == 9  # recorder, monitor, 3 robots, trajectory, 2 followers, tuner
    assert not [node for node, pid in pids.items() if alive(pid)]
    assert os.path.getsize(os.path.join(out, 'logs', 'leader.log')) > 0
    check_bag_and_report(out, metrics)


def test_external_bases_run_behind_cmd_vel_and_odom(tmp_path):
    out = str(tmp_path / 'run')
    done = subprocess.run([SCRIPT, '--scenario', 'circle', '--duration', '12', '--base',
                           'external', '--tuner', 'off', '--out', out],
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        metrics = json.load(stream)
    assert metrics['leader']['settling_time_s'] < 4.0
    pids = pids_of(out)
    assert {'leader_base', 'follower_1_base', 'follower_2_base', 'leader'} <= set(pids)
    assert len(pids) == 11 and not [node for node, pid in pids.items() if alive(pid)]
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    frames = set()
    with open(os.path.join(out, 'bag', 'bag_0.mcap'), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=['/follower_1/cmd_vel']):
            frames.add(msg.header.frame_id)
    assert frames == {'follower_1/base_link'}


def test_containers_run_every_node_and_keep_the_bag_complete(tmp_path):
    out = str(tmp_path / 'run')
    done = subprocess.run([SCRIPT, '--scenario', 'circle', '--duration', '12', '--containers',
                           '2', '--out', out], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    with open(os.path.join(out, 'metrics.json'), encoding='utf-8') as stream:
        metrics = json.load(stream)
    pids = pids_of(out)
    assert len(pids) == 9 and len(set(pids.values())) == 3   # recorder + 2 containers
    assert not [node for node, pid in pids.items() if alive(pid)]
    assert metrics['leader']['settling_time_s'] < 4.0
    check_bag_and_report(out, metrics)
    for bad in ('0', '-1', '1.5'):
        refused = subprocess.run([SCRIPT, '--containers', bad, '--out', str(tmp_path / bad)],
                                 capture_output=True, text=True, timeout=30)
        assert refused.returncode == 2
        assert f"--containers must be a whole number >= 1, got '{bad}'" in refused.stderr


def check_with_rosbags(bag, counts):
    """A second independent reader (rosbags) opens the bag directory and decodes everything."""
    from pathlib import Path
    from rosbags.highlevel import AnyReader
    decoded = {}
    with AnyReader([Path(bag)]) as reader:
        assert reader.message_count == sum(counts.values())
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            decoded[connection.topic] = decoded.get(connection.topic, 0) + 1
    assert decoded == counts


def check_bag_and_report(out, metrics):
    """The run's bag decodes with an independent reader; its report agrees with the run."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts, times = {}, {}
    with open(os.path.join(out, 'bag', 'bag_0.mcap'), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            assert decoded is not None
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.setdefault(channel.topic, []).append(message.log_time)
    with open(os.path.join(out, 'bag', 'metadata.yaml'), encoding='utf-8') as stream:
        import yaml
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count']} == counts
    # 50 Hz topics hold rate x time within 2 %, over the run proper: from 2 s after the
    # trajectory's t = 0 (the follower and tuner processes are still starting then, and on two
    # cores that burst makes robots miss ticks; metrics.json counts those) to its last tick.
    start, end = times['/leader/reference'][0] + 2_000_000_000, times['/leader/reference'][-1]
    for topic in ('/leader/ground_truth', '/follower_1/ground_truth', '/formation/odom'):
        inside = sum(start <= t <= end for t in times[topic])
        expected = (end - start) * 1e-9 * 50.0 * (3 if topic == '/formation/odom' else 1)
        assert abs(inside - expected) <= 0.02 * expected, topic
    # The monitor's markers for Foxglove: 10 Hz, decoded above by mcap-ros2-support.
    markers = sum(start <= t <= end for t in times['/formation/markers'])
    assert abs(markers - (end - start) * 1e-9 * 10.0) <= 0.1 * (end - start) * 1e-9 * 10.0
    check_with_rosbags(os.path.join(out, 'bag'), counts)
    with open(os.path.join(out, 'report', 'metrics.json'), encoding='utf-8') as stream:
        report = json.load(stream)
    assert report['leader']['rms_error_m'] == pytest.approx(metrics['leader']['rms_error_m'],
                                                            rel=0.1, abs=2e-4)
    for name, follower in metrics['followers'].items():
        assert report['followers'][name]['rms_formation_error_m'] == pytest.approx(
            follower['rms_formation_error_m'], rel=0.1, abs=2e-4)
    for figure in ('xy.png', 'leader_error.png', 'formation_error.png', 'gains.png'):
        assert os.path.getsize(os.path.join(out, 'report', figure)) > 10_000
    with open(os.path.join(out, 'report', 'summary.md'), encoding='utf-8') as stream:
        assert '![paths](xy.png)' in stream.read()


def test_sigint_stops_every_node(tmp_path):
    out = str(tmp_path / 'run')
    # As from a terminal: a shell that starts with SIGINT ignored cannot trap it, and this
    # process may have inherited that (a background job of a non-interactive shell, nohup).
    run = subprocess.Popen([SCRIPT, '--scenario', 'daisy', '--duration', '60', '--out', out],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if os.path.exists(os.path.join(out, 'pids.tsv')) and len(pids_of(out)) == 9:
                break
            run.wait(timeout=0.2) if run.poll() is not None else time.sleep(0.2)
        pids = pids_of(out)
        time.sleep(2.0)  # let the nodes come up before the interrupt
        run.send_signal(signal.SIGINT)
        run.communicate(timeout=30)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 1  # interrupted runs say so
    assert not [node for node, pid in pids.items() if alive(pid)]
    assert os.path.exists(os.path.join(out, 'metrics.json'))


def test_bad_scenario_fails_before_starting_anything(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('trajectory: {type: spiral}\ninitial_poses: {leader: [0, 0, 0]}\n')
    done = subprocess.run([SCRIPT, '--scenario', str(bad), '--out', str(tmp_path / 'run')],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "bad.yaml: trajectory.type 'spiral' is not one of" in done.stderr
    assert not os.path.exists(tmp_path / 'run' / 'nodes.tsv')


def test_unknown_argument_is_rejected():
    done = subprocess.run([SCRIPT, '--speed', '2'], capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "unknown argument '--speed'" in done.stderr
