import numpy as np
import pytest

from omni_robot.plant import PlantConfig
from omni_robot.kinematics import wrap_angle
from omni_robot.pose_filter import FilterConfigError, PoseKalmanFilter
from omni_robot.robot_core import RobotConfig, RobotCore
from omni_robot.sensor import PoseSensor


def test_hand_computed_step():
    kf = PoseKalmanFilter((0.0, 0.0, 0.0), process_noise_density=(1.0, 1.0, 1.0),
                          measurement_variance=(2.0, 2.0, 2.0), initial_variance=(1.0, 1.0, 1.0))
    kf.predict((1.0, 0.0, 0.0), 1.0)     # x- = (1, 0, 0), P- = 1 + 1 = 2
    kf.update((3.0, 0.0, 0.0))           # K = 2 / (2 + 2) = 0.5, x = 1 + 0.5 * 2 = 2
    np.testing.assert_allclose(kf.state, (2.0, 0.0, 0.0))
    np.testing.assert_allclose(kf.covariance, np.eye(3))  # (1 - K)^2 P- + K^2 R = 0.5 + 0.5


def test_heading_innovation_is_wrapped():
    kf = PoseKalmanFilter((0.0, 0.0, 3.0), initial_variance=(1, 1, 1),
                          measurement_variance=(1, 1, 1))
    innovation = kf.update((0.0, 0.0, -2.9))
    assert innovation[2] == pytest.approx(2 * np.pi - 5.9)
    # 3.0 + 0.5 * 0.3832 = 3.1916 crosses pi and wraps.
    assert kf.state[2] == pytest.approx(3.0 + 0.5 * (2 * np.pi - 5.9) - 2 * np.pi)


def test_covariance_stays_symmetric_positive_definite():
    rng = np.random.default_rng(7)
    kf = PoseKalmanFilter((0, 0, 0), process_noise_density=(1e-6, 1e-3, 1e2),
                          measurement_variance=(1e-12, 1e-3, 1e3))
    for _ in range(2000):
        kf.predict(rng.normal(size=3), 0.02)
        kf.update(rng.normal(size=3))
        np.testing.assert_array_equal(kf.covariance, kf.covariance.T)
        assert np.all(np.linalg.eigvalsh(kf.covariance) > 0.0)


def test_kf_beats_the_raw_measurement_on_a_noisy_run():
    config = RobotConfig(sensor=PoseSensor(sigma_xy=0.02, sigma_theta=0.02),
                         plant=PlantConfig(wheel_speed_noise_std=0.2),
                         kf_measurement_variance=(4e-4, 4e-4, 4e-4))
    core = RobotCore(config, (1.75, 0.0, np.pi / 4), np.random.default_rng(11))
    raw, est = [], []
    for k in range(1500):
        t = 0.02 * k
        ref = np.array([1.75 * np.cos(0.35 * t), 1.75 * np.sin(0.35 * t), np.pi / 4])
        vel = np.array([-0.6125 * np.sin(0.35 * t), 0.6125 * np.cos(0.35 * t), 0.0])
        result = core.step(ref, vel, 0.02)
        raw.append(result.measurement[:2] - result.true_pose[:2])
        est.append(result.estimate[:2] - result.true_pose[:2])
    rms_raw = np.sqrt(np.mean(np.square(raw)))
    rms_est = np.sqrt(np.mean(np.square(est)))
    assert rms_raw == pytest.approx(0.02, rel=0.05)
    assert rms_est < 0.6 * rms_raw


def test_batched_filter_equals_individual_filters():
    rng = np.random.default_rng(2)
    states, u, z = rng.normal(size=(3, 5, 3))
    batch = PoseKalmanFilter(states)
    batch.predict(u, 0.02)
    batch.update(z)
    for i in range(5):
        single = PoseKalmanFilter(states[i])
        single.predict(u[i], 0.02)
        single.update(z[i])
        np.testing.assert_allclose(single.state, batch.state[i])
        np.testing.assert_allclose(single.covariance, batch.covariance[i])


def test_config_validation():
    with pytest.raises(FilterConfigError, match=r'R must be > 0, got \[0\.0, 1\.0, 1\.0\]'):
        PoseKalmanFilter((0, 0, 0), measurement_variance=(0.0, 1.0, 1.0))
    with pytest.raises(FilterConfigError, match='Q must be >= 0'):
        PoseKalmanFilter((0, 0, 0), process_noise_density=(-1.0, 1.0, 1.0))
    with pytest.raises(FilterConfigError, match='Q must be 3 finite values'):
        PoseKalmanFilter((0, 0, 0), process_noise_density=(1.0, 1.0))


def matrix_filter_step(state, covariance, velocity, dt, measurement, q, r):
    """The filter's step with full matrices (eq. 1-2, Joseph form), to hold the per-axis one to."""
    state = state + dt * velocity
    state[2] = wrap_angle(state[2])
    prior = covariance + dt * np.diag(q)
    innovation = measurement - state
    innovation[2] = wrap_angle(innovation[2])
    gain = prior @ np.linalg.inv(prior + np.diag(r))
    state = state + gain @ innovation
    state[2] = wrap_angle(state[2])
    residual = np.eye(3) - gain
    return state, residual @ prior @ residual.T + gain @ np.diag(r) @ gain.T


def test_the_per_axis_filter_is_the_matrix_filter():
    rng = np.random.default_rng(5)
    q, r, p0 = rng.uniform(1e-6, 1e-1, size=(3, 3))
    kf = PoseKalmanFilter((0.1, -0.2, 3.0), process_noise_density=q, measurement_variance=r,
                          initial_variance=p0)
    state, covariance = np.array([0.1, -0.2, 3.0]), np.diag(p0)
    for _ in range(300):
        velocity, measurement = rng.normal(size=3), rng.normal(size=3) * (1, 1, 3)
        kf.predict(velocity, 0.02)
        kf.update(measurement)
        state, covariance = matrix_filter_step(state, covariance, velocity, 0.02, measurement, q, r)
        np.testing.assert_allclose(kf.state, state, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(kf.covariance, covariance, rtol=1e-12, atol=1e-15)
