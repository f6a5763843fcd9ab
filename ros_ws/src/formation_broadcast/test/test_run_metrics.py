import numpy as np
import pytest

from formation_broadcast.formation import Offset
from formation_broadcast.run_metrics import RunMetrics, missed_ticks_by_window
from formation_broadcast.trajectories import Circle


def synthetic_run(leader_bias=0.0, follower_bias=0.0, drop_every=0):
    """A perfect circle run with constant position biases, sampled at 50 Hz for 20 s."""
    metrics = RunMetrics('leader', {'follower_1': Offset(-1.0, 0.6)}, rate_hz=50.0,
                         steady_from_s=10.0)
    circle = Circle()
    for k in range(1000):
        t = 100.0 + 0.02 * k
        ref, vel = circle.sample(t - 100.0)
        metrics.add_reference(t, ref, vel)
        if drop_every and k % drop_every == 0:
            continue
        leader = ref + (leader_bias, 0.0, 0.0)
        metrics.add_ground_truth('leader', t + 0.005, leader + 0.005 * vel, vel)
        c, s = np.cos(leader[2]), np.sin(leader[2])
        slot = leader + (c * -1.0 - s * 0.6, s * -1.0 + c * 0.6, 0.0)
        metrics.add_ground_truth('follower_1', t + 0.011, slot + 0.011 * vel + (0, follower_bias, 0),
                                 vel)
    return metrics


def test_perfect_run_has_zero_error_and_no_missed_ticks():
    result = synthetic_run().compute('circle', 20.0, False)
    assert result['leader']['settling_time_s'] == pytest.approx(0.005)
    assert result['leader']['rms_error_m'] < 1e-4
    assert result['followers']['follower_1']['rms_formation_error_m'] < 1e-3
    assert result['ticks']['leader'] == {'expected': 1000, 'missed': 0}


def test_biases_are_measured():
    result = synthetic_run(leader_bias=0.01, follower_bias=0.02).compute('circle', 20.0, False)
    assert result['leader']['rms_error_m'] == pytest.approx(0.01, abs=2e-4)
    assert result['leader']['max_error_m'] == pytest.approx(0.01, abs=2e-4)
    assert result['followers']['follower_1']['rms_formation_error_m'] == pytest.approx(0.02,
                                                                                      abs=1e-3)


def test_never_settled_and_missed_ticks():
    result = synthetic_run(leader_bias=0.1, drop_every=10).compute('circle', 20.0, True)
    assert result['leader']['settling_time_s'] is None
    # k = 0, 10, ..., 990 dropped: samples k = 1..999 span 999 ticks, 900 received.
    assert result['ticks']['leader'] == {'expected': 999, 'missed': 99}
    assert result['noise'] is True


def test_timeseries_round_trip(tmp_path):
    metrics = synthetic_run()
    metrics.save_timeseries(tmp_path / 'series.npz')
    data = np.load(tmp_path / 'series.npz')
    assert data['leader_pose'].shape == (1000, 3)
    assert data['reference_t'][0] == 100.0


def zoh_formation_error(phase_s, steps=1500, period=0.02):
    """The follower's RMS formation error (:class:`RunMetrics`) of a leader and a follower,
    identical simulated robots tracking the circle and their exact slot, the follower's ticks
    ``phase_s`` after the leader's."""
    from formation_broadcast.formation import follower_reference
    from omni_robot.robot_core import RobotConfig, RobotCore
    offset = Offset(-1.0, 0.6)
    metrics = RunMetrics('leader', {'follower_1': offset}, rate_hz=50.0, steady_from_s=10.0)
    circle = Circle()

    def slot(t):
        return follower_reference(*circle.sample(t), offset)

    for name, reference, start in (('leader', circle.sample, 0.0), ('follower_1', slot, phase_s)):
        robot = RobotCore(RobotConfig(lead=(0.5 * period,) * 3), reference(start)[0],
                          np.random.default_rng(0))
        t = start
        for _ in range(steps):
            pose, velocity = reference(t)
            # The slot turns with the leader at a constant heading: the leader's acceleration.
            acceleration = np.append(-circle.omega ** 2 * circle.sample(t)[0][:2], 0.0)
            robot.step(pose, velocity, period, acceleration)
            t += period
            if name == 'leader':
                metrics.add_reference(t, *circle.sample(t))
            metrics.add_ground_truth(name, t, robot.plant.pose, robot.plant.velocity)
    return metrics.compute('circle', steps * period, False)['followers']['follower_1'][
        'rms_formation_error_m']


def test_timeseries_saved_and_loaded_give_the_same_metrics(tmp_path):
    metrics = synthetic_run(leader_bias=0.01, follower_bias=0.02)
    metrics.save_timeseries(tmp_path / 'series.npz')
    loaded = RunMetrics('leader', {'follower_1': Offset(-1.0, 0.6)}, rate_hz=50.0,
                        steady_from_s=10.0)
    loaded.load_timeseries(tmp_path / 'series.npz')
    assert loaded.compute('circle', 20.0, False) == metrics.compute('circle', 20.0, False)


def test_two_zoh_robots_out_of_phase_differ_by_the_chords_sag():
    # Each robot moves in straight 20 ms chords; the leader's interpolated pose between its
    # ticks is on a chord, a (phi (T - phi)) / 2 inside the circle (a = R w^2): up to
    # a T^2 / 8 = 10.7 um on the paper's circle when the timers are half a period apart. So a
    # noise-free follower's RMS at micrometres depends on its timer's phase.
    sag = 0.5 * 1.75 * 0.35 ** 2 * 0.01 * 0.01
    assert zoh_formation_error(0.0) < 0.5e-6
    assert zoh_formation_error(0.01) == pytest.approx(sag, rel=0.1)
    assert zoh_formation_error(0.005) == pytest.approx(0.5 * 1.75 * 0.35 ** 2 * 0.005 * 0.015,
                                                       rel=0.1)


def test_missed_ticks_are_counted_in_the_window_of_the_stamp_after_the_gap():
    period = 0.02
    a = np.arange(0.0, 4.0, period)                  # 200 ticks, none missed
    b = np.delete(a, [10, 11, 12, 150])               # 3 missed ending at 0.26 s, 1 at 3.02 s
    counts = missed_ticks_by_window([a, b], 50.0, 2.0)
    assert counts == [3, 1]
    assert missed_ticks_by_window([a + 1.0, []], 50.0, 1.0) == [0, 0, 0, 0]
    assert missed_ticks_by_window([], 50.0, 2.0) == []
