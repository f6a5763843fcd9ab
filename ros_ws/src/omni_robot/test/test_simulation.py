import numpy as np
import pytest

from omni_robot.metrics import error_summary, position_error, settling_time
from omni_robot.robot_core import RobotConfig, RobotCore
from omni_robot.simulation import simulate_tracking

RADIUS, OMEGA = 1.75, 0.35
#: Documented start pose of the single-robot circle run (README, docs/ALGORITHMS.md).
START_POSE = (1.25, -0.5, 0.0)


def circle(t):
    pose = np.array([RADIUS * np.cos(OMEGA * t), RADIUS * np.sin(OMEGA * t), np.pi / 4])
    velocity = RADIUS * OMEGA * np.array([-np.sin(OMEGA * t), np.cos(OMEGA * t), 0.0])
    return pose, velocity


def test_offline_circle_converges_like_the_paper():
    core = RobotCore(RobotConfig(), START_POSE, np.random.default_rng(0))
    log = simulate_tracking(core, circle, 40.0, 0.02)
    error = position_error(log.true_pose, log.reference_pose)
    summary = error_summary(log.time, error, steady_from=10.0)
    assert error[0] > 0.5
    assert summary['settling_time_s'] < 4.0   # the paper's Fig. 10: tracked within 4 s
    assert summary['rms_m'] < 0.005
    heading_error = np.abs(log.true_pose[-1, 2] - np.pi / 4)
    assert heading_error < 1e-3


def test_offline_run_is_reproducible_with_noise():
    from omni_robot.plant import PlantConfig
    from omni_robot.sensor import PoseSensor
    config = RobotConfig(sensor=PoseSensor(0.01, 0.01), plant=PlantConfig(wheel_speed_noise_std=0.2))
    logs = [simulate_tracking(RobotCore(config, START_POSE, np.random.default_rng(9)),
                              circle, 5.0, 0.02) for _ in range(2)]
    np.testing.assert_array_equal(logs[0].true_pose, logs[1].true_pose)


def test_settling_time_cases():
    t = np.arange(6.0)
    assert settling_time(t, [0.5, 0.2, 0.01, 0.02, 0.01, 0.0]) == 2.0
    assert settling_time(t, [0.5, 0.01, 0.06, 0.02, 0.01, 0.0]) == 3.0
    assert settling_time(t, [0.0] * 6) == 0.0
    assert settling_time(t, [0.0, 0.0, 0.0, 0.0, 0.0, 0.1]) is None
    assert settling_time([], []) is None


def test_error_summary_window():
    t = np.arange(0.0, 20.0, 1.0)
    e = np.where(t < 10, 1.0, 0.03)
    summary = error_summary(t, e, steady_from=10.0)
    assert summary == {'settling_time_s': 10.0, 'rms_m': pytest.approx(0.03),
                       'max_m': pytest.approx(0.03)}
