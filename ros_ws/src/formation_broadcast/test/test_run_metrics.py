import numpy as np
import pytest

from formation_broadcast.formation import Offset
from formation_broadcast.run_metrics import RunMetrics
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
