"""Executor test of the tuner with a robot; a bad artifact stops the tuner before it publishes."""

import os
import subprocess
import time

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray

from gakf_tuner.adapter import AdaptationSettings
from gakf_tuner.artifact import load_artifact, save_artifact
from gakf_tuner.training import Encoding
from gakf_tuner.tuner_node import FormationTuning, RobotTuning, TunerNode, default_artifact
from formation_broadcast.trajectories import Circle
from omni_robot.messages import make_odometry
from omni_robot.robot_node import RobotNode

pytestmark = pytest.mark.ros


def write_artifact(path, seed=0, adaptation=None):
    encoding = Encoding() if adaptation is None else Encoding(adaptation=adaptation)
    params = encoding.decode(encoding.random(np.random.default_rng(seed), 1)[0])
    save_artifact(str(path), params, {'seed': seed})
    return params


def spin_nodes(context, nodes, seconds, read, done=lambda: False):
    """Spin ``nodes`` on one executor for ``seconds`` (or until ``done()``); returns ``read()``
    taken before they are destroyed."""
    executor = SingleThreadedExecutor(context=context)
    try:
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not done():
            executor.spin_once(timeout_sec=0.01)
        return read()
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()


def test_tuner_publishes_finite_bounded_gains_that_the_robot_applies(ros_context, tmp_path):
    params = write_artifact(tmp_path / 'a.yaml')
    robot = RobotNode(node_name='r1', context=ros_context, parameter_overrides=[
        Parameter('name', value='r1'), Parameter('initial_pose', value=[1.25, -0.5, 0.0])])
    tuner = TunerNode(context=ros_context, parameter_overrides=[
        Parameter('params_file', value=str(tmp_path / 'a.yaml')),
        Parameter('robots', value=['r1'])])
    peer = Node('peer', context=ros_context)
    reference = peer.create_publisher(Odometry, '/r1/reference', qos_profile_sensor_data)
    gains = []
    peer.create_subscription(Float64MultiArray, '/r1/gains', gains.append, 10)
    circle, start = Circle(), time.monotonic()

    def publish_reference():
        pose, velocity = circle.sample(time.monotonic() - start)
        reference.publish(make_odometry(peer.get_clock().now().to_msg(), 'r1', pose, velocity))

    peer.create_timer(0.02, publish_reference)
    robot_kp = spin_nodes(ros_context, (robot, tuner, peer), 4.0,
                          lambda: robot.core.controller.kp.copy())
    assert len(gains) > 100
    assert tuner.tuning['r1'].steps > 100
    data = np.array([g.data for g in gains])
    assert data.shape[1] == 9 and np.all(np.isfinite(data))
    for column, name in zip(range(0, 9, 3), ('kp', 'ki', 'kd')):
        lo, hi = params.bounds[name]
        assert np.all((data[:, column:column + 3] >= lo) & (data[:, column:column + 3] <= hi))
    assert not np.allclose(data[-1], data[0])  # the gains adapted
    np.testing.assert_allclose(data[0, :3], params.kp)
    assert any(np.array_equal(robot_kp, row[:3]) for row in data[-10:])  # the robot applies them


def test_adaptation_off_publishes_the_initial_gains_once_a_second(ros_context, tmp_path):
    # Unchanged gains are not republished every tick (a robot would see nothing new 50 times
    # a second), only once a second for a robot that starts late.
    params = write_artifact(tmp_path / 'a.yaml', seed=1)
    tuner = TunerNode(context=ros_context, parameter_overrides=[
        Parameter('params_file', value=str(tmp_path / 'a.yaml')),
        Parameter('robots', value=['r1']), Parameter('adapt', value=False)])
    peer = Node('peer', context=ros_context)
    gains = []
    peer.create_subscription(Float64MultiArray, '/r1/gains', gains.append, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(tuner)
        executor.add_node(peer)
        deadline = time.monotonic() + 2.5
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        kp, ki, kd = tuner.gains('r1')
        np.testing.assert_array_equal(kp, params.kp)
        assert not tuner.formation.adapter.adapt
    finally:
        executor.shutdown()
        tuner.destroy_node()
        peer.destroy_node()
    assert 2 <= len(gains) <= 3  # 2.5 s: at 0 s, 1 s and perhaps 2 s (the first may be lost)
    np.testing.assert_array_equal(gains[-1].data[:3], params.kp)


def test_commands_in_a_wrong_frame_and_unknown_robots_are_rejected(ros_context, tmp_path, spin):
    write_artifact(tmp_path / 'a.yaml')
    tuner = TunerNode(context=ros_context, parameter_overrides=[
        Parameter('params_file', value=str(tmp_path / 'a.yaml')),
        Parameter('robots', value=['r1'])])
    peer = Node('peer', context=ros_context)
    command = peer.create_publisher(TwistStamped, '/r1/cmd', qos_profile_sensor_data)
    broadcast = peer.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(tuner)
        executor.add_node(peer)
        assert spin(executor, lambda: command.get_subscription_count() > 0 and
                    broadcast.get_subscription_count() > 0, 5.0)
        bad = TwistStamped()
        bad.header.frame_id = 'base_link'
        command.publish(bad)
        broadcast.publish(make_odometry(peer.get_clock().now().to_msg(), 'intruder',
                                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        assert spin(executor, lambda: tuner.rejected['wrong_frame'] == 1 and
                    tuner.rejected['unknown_robot'] == 1, 3.0)
        assert tuner.tuning['r1'].commands == {}
        (_, robot, health), = tuner.health()
        assert robot == 'r1' and health.values['rejected'] == 2
        assert health.message == 'no estimate/command pair to adapt on'
    finally:
        executor.shutdown()
        tuner.destroy_node()
        peer.destroy_node()


def run_tuner_on_edited_artifact(tmp_path, old, new):
    """Exit code and stderr of the tuner executable on an artifact with ``old`` -> ``new``."""
    write_artifact(tmp_path / 'a.yaml')
    text = (tmp_path / 'a.yaml').read_text()
    assert old in text
    (tmp_path / 'a.yaml').write_text(text.replace(old, new))
    exe = os.path.join(os.environ['COLCON_PREFIX_PATH'].split(':')[0], 'gakf_tuner', 'lib',
                       'gakf_tuner', 'tuner')
    done = subprocess.run([exe, '--ros-args', '-p', f'params_file:={tmp_path / "a.yaml"}'],
                          capture_output=True, text=True, timeout=60)
    return done.returncode, done.stderr


def test_bad_artifact_exits_non_zero_naming_the_field(tmp_path):
    code, stderr = run_tuner_on_edited_artifact(tmp_path, 'format_version: 2',
                                                'format_version: 7')
    assert code == 2
    assert 'format_version: must be one of [1, 2], got 7' in stderr


def test_the_leader_gets_the_adapters_lead_and_a_follower_half_a_tick(ros_context, tmp_path):
    write_artifact(tmp_path / 'a.yaml', adaptation=AdaptationSettings(initial_lead=0.05))
    robot = RobotNode(node_name='r1', context=ros_context, parameter_overrides=[
        Parameter('name', value='r1'), Parameter('initial_pose', value=[1.25, -0.5, 0.0])])
    tuner = TunerNode(context=ros_context, parameter_overrides=[
        Parameter('params_file', value=str(tmp_path / 'a.yaml')),
        Parameter('robots', value=['r1', 'r2']), Parameter('leaders', value=['r1']),
        Parameter('adapt', value=False)])
    peer = Node('peer', context=ros_context)
    gains = {'r1': [], 'r2': []}
    for name, received in gains.items():
        peer.create_subscription(Float64MultiArray, f'/{name}/gains', received.append, 10)
    robot_lead = spin_nodes(ros_context, (robot, tuner, peer), 5.0,
                            lambda: robot.core.controller.lead.copy(),
                            done=lambda: gains['r1'] and gains['r2'] and robot.gain_updates
                            and robot.applied_gains is robot.controller_gains)
    leader, follower = gains['r1'][-1].data, gains['r2'][-1].data
    assert len(leader) == len(follower) == 15
    np.testing.assert_array_equal(leader[9:12], 1.0)  # no feedforward correction: g = 1
    np.testing.assert_allclose(leader[12:], 0.05)
    np.testing.assert_allclose(follower[12:], 0.01)  # half the 50 Hz tick
    np.testing.assert_allclose(robot_lead, 0.05)  # the robot applies it


def test_leaders_outside_the_robots_are_refused(ros_context, tmp_path):
    write_artifact(tmp_path / 'a.yaml')
    with pytest.raises(ValueError, match=r"leaders \['boss'\] are not among robots \['r1'\]"):
        TunerNode(context=ros_context, parameter_overrides=[
            Parameter('params_file', value=str(tmp_path / 'a.yaml')),
            Parameter('robots', value=['r1']), Parameter('leaders', value=['boss'])])


def test_a_late_estimate_is_compared_with_the_reference_of_its_own_stamp(tmp_path):
    tuning = RobotTuning()
    assert tuning.reference_at(100) is None
    for stamp in (100, 120, 140, 160):
        tuning.add_reference(np.full(3, stamp), np.zeros(3), stamp, max_gap_s=1.0)
    assert tuning.reference_at(145)[2] == 140  # a late estimate: not the newest (160)
    assert tuning.reference_at(160)[2] == 160
    assert tuning.reference_at(50)[2] == 100  # older than every reference kept: the oldest


def test_a_reference_carries_the_acceleration_from_the_previous_one(tmp_path):
    tuning = RobotTuning()
    tuning.add_reference(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0, max_gap_s=0.5)
    tuning.add_reference(np.zeros(3), np.array([1.1, -0.2, 0.0]), 20_000_000, max_gap_s=0.5)
    tuning.add_reference(np.zeros(3), np.array([1.0, 0.0, 0.0]), 620_000_000, max_gap_s=0.5)
    np.testing.assert_allclose(tuning.references[0][3], 0.0)  # the first: none
    np.testing.assert_allclose(tuning.references[1][3], [5.0, -10.0, 0.0], rtol=1e-9)
    np.testing.assert_allclose(tuning.references[2][3], 0.0)  # 0.6 s later: a restart


def test_every_new_pair_is_returned_oldest_first_once(tmp_path):
    tuning = RobotTuning()
    for stamp in (100, 120, 140):
        tuning.estimates.append((stamp, np.full(3, stamp / 1000)))
    tuning.commands.update({100: np.zeros(3), 140: np.ones(3)})  # 120's command not here yet
    assert [pair[0] for pair in tuning.new_pairs()] == [100, 140]
    tuning.last_stamp = 100  # stepped through 100: a tick that missed 140 still gets it
    tuning.commands[120] = np.zeros(3)
    assert [pair[0] for pair in tuning.new_pairs()] == [120, 140]
    np.testing.assert_array_equal(tuning.new_pairs()[1][2], np.ones(3))
    tuning.last_stamp = 140
    assert tuning.new_pairs() == []


def test_one_tick_steps_the_adapter_through_every_new_pair(ros_context, tmp_path):
    write_artifact(tmp_path / 'a.yaml')
    tuner = TunerNode(context=ros_context, parameter_overrides=[
        Parameter('params_file', value=str(tmp_path / 'a.yaml')),
        Parameter('robots', value=['r1'])])
    try:
        tuning = tuner.tuning['r1']
        tuning.add_reference(np.zeros(3), np.array([0.1, 0.0, 0.0]), 0, max_gap_s=0.5)
        for k in range(3):
            stamp = k * 20_000_000
            tuning.estimates.append((stamp, np.array([0.002 * k, 0.0, 0.0])))
            tuning.commands[stamp] = np.array([0.1, 0.0, 0.0])
        tuner.formation.adapt(0.5, 30.0)
        # The first pair only starts the differences; the two after it are both steps.
        assert tuning.steps == 2 and tuning.last_stamp == 40_000_000
        tuner.formation.adapt(0.5, 30.0)
        assert tuning.steps == 2  # nothing new
    finally:
        tuner.destroy_node()


def straight_run(formation, stamps_ms, with_reference):
    """The robot at 0.5 m/s along x on a nominal plant: pose = reference = 0.5 t, command 0.5;
    references only where ``with_reference(ms)``; one pair per tick. Returns per pair whether
    the adapter took a gain step."""
    command = np.array([0.5, 0.0, 0.0])
    tuning = formation.tuning['r']
    stepped = []
    for ms in stamps_ms:
        stamp, pose = ms * 1_000_000, np.array([0.5e-3 * ms, 0.0, 0.0])
        if with_reference(ms):
            tuning.add_reference(pose, command, stamp, max_gap_s=0.5)
        tuning.estimates.append((stamp, pose))
        tuning.commands[stamp] = command
        stepped.append('r' in formation.adapt(reference_timeout=0.5, max_wheel_speed=30.0))
    return stepped


def test_pairs_skipped_for_a_stale_reference_do_not_count_as_one_tick():
    """The chaos run's collapse (K_P 12 -> 0.01, plant gain 1.47): the trajectory restarted,
    the pairs of 0.7 s without a fresh reference were skipped, and the first pair after them
    was divided by one tick (the last pair visited) while its pose had moved 0.35 m since the
    adapter's previous sample: a 17 m/s velocity and a noise sample of ~(0.35 m)^2."""
    formation = FormationTuning(load_artifact(default_artifact())[0], ['r'])
    stamps = range(0, 3000, 20)
    stepped = straight_run(formation, stamps, lambda ms: not 1000 < ms < 1700)
    adapter = formation.adapter
    assert adapter.noise_variance[0] < 1e-12
    assert adapter.bandwidth_factor[0] == pytest.approx(1.0)
    np.testing.assert_allclose(formation.plant_gain('r'), 1.0, atol=0.02)
    stale = [ms for ms, s in zip(stamps, stepped) if not s]
    # The first pair; the skipped ones (reference older than 0.5 s from 1.5 s on); the one
    # that restarts the differences.
    assert stale == [0, *range(1520, 1720, 20)]
    assert formation.tuning['r'].steps == len(stamps) - len(stale)


def test_a_gap_in_the_estimates_restarts_the_differences():
    """Estimates lost for 0.4 s (> MAX_PAIR_GAP_S) with fresh references: the pair after the
    gap only starts the differences again; a gap of 0.1 s is stepped over its true length."""
    formation = FormationTuning(load_artifact(default_artifact())[0], ['r'])
    stamps = [*range(0, 1000, 20), *range(1400, 1600, 20), *range(1700, 2000, 20)]
    stepped = straight_run(formation, stamps, lambda ms: True)
    assert [ms for ms, s in zip(stamps, stepped) if not s] == [0, 1400]
    assert formation.adapter.noise_variance[0] < 1e-12
    np.testing.assert_allclose(formation.plant_gain('r'), 1.0, atol=0.02)


def test_robots_with_more_new_pairs_take_more_rounds_and_the_others_keep_still():
    """One tick: r1 has two new pairs, r2 one, r3 none. r1 is stepped twice, r2 once
    (round 1), r3's element is left exactly as it was (masked out)."""
    formation = FormationTuning(load_artifact(default_artifact())[0], ['r1', 'r2', 'r3'])
    command = np.array([0.5, 0.0, 0.0])
    for robot in formation.robots:
        formation.tuning[robot].add_reference(np.zeros(3), command, 0, max_gap_s=0.5)

    def pair(robot, ms):
        formation.tuning[robot].estimates.append((ms * 1_000_000, np.array([5e-4 * ms, 0, 0])))
        formation.tuning[robot].commands[ms * 1_000_000] = command
    for robot in formation.robots:
        pair(robot, 0)
    formation.adapt(0.5, 30.0)  # the first pair of each only starts the differences
    before = formation.adapter.gains[2].copy(), formation.adapter.network.weights[2].copy()
    for robot, ms in (('r1', 20), ('r1', 40), ('r2', 20)):
        pair(robot, ms)
    assert formation.adapt(0.5, 30.0) == {'r1', 'r2'}
    assert [formation.tuning[r].steps for r in formation.robots] == [2, 1, 0]
    np.testing.assert_array_equal(formation.adapter.gains[2], before[0])
    np.testing.assert_array_equal(formation.adapter.network.weights[2], before[1])
