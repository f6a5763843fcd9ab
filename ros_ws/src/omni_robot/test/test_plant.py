import math

import numpy as np
import pytest

from omni_robot.kinematics import OmniGeometry, wheel_matrix_pinv
from omni_robot.plant import OmniPlant, PlantConfig, PlantConfigError


def test_wheel_speeds_integrated_with_pinv_reproduce_the_pose():
    rng = np.random.default_rng(0)
    plant = OmniPlant(PlantConfig(wheel_speed_noise_std=0.5), (0.3, -0.2, 0.1), rng)
    pose = np.array([0.3, -0.2, 0.1])
    for _ in range(200):
        applied = plant.step(rng.uniform(-20, 20, 4), 0.02)
        pose = pose + 0.02 * wheel_matrix_pinv(pose[2]) @ (0.0508 * applied)
    np.testing.assert_allclose(plant.pose[:2], pose[:2], atol=1e-12)
    assert math.remainder(plant.pose[2] - pose[2], 2 * math.pi) == pytest.approx(0, abs=1e-12)


def test_speed_limit_is_never_exceeded_even_with_noise():
    plant = OmniPlant(PlantConfig(max_wheel_speed=10.0, wheel_speed_noise_std=5.0),
                      (0, 0, 0), np.random.default_rng(1))
    for _ in range(100):
        assert np.all(np.abs(plant.step([100.0, -100.0, 9.9, 0.0], 0.02)) <= 10.0)


def test_motor_lag_is_an_exact_first_order_step_response():
    plant = OmniPlant(PlantConfig(motor_time_constant=0.1), (0, 0, 0), np.random.default_rng(0))
    for _ in range(5):
        applied = plant.step([10.0, 10.0, 10.0, 10.0], 0.02)
    np.testing.assert_allclose(applied, 10.0 * (1 - math.exp(-0.1 / 0.1)))


def test_noise_is_reproducible_for_a_seed():
    runs = []
    for _ in range(2):
        plant = OmniPlant(PlantConfig(wheel_speed_noise_std=0.3), (0, 0, 0),
                          np.random.default_rng(42))
        runs.append([plant.step([1, 2, 3, 4], 0.02) for _ in range(10)])
    np.testing.assert_array_equal(runs[0], runs[1])


def test_slip_and_radius_mismatch_scale_the_motion():
    config = PlantConfig(geometry=OmniGeometry(wheel_radius=0.0508 * 0.8), slip=0.5)
    plant = OmniPlant(config, (0, 0, 0), np.random.default_rng(0))
    plant.step([10, 10, 10, 10], 1.0)
    # Pure rotation: theta_dot = r (1 - slip) * 4 * 10 / (4 L).
    assert plant.pose[2] == pytest.approx(0.0508 * 0.8 * 0.5 * 10 / 0.25)


def test_non_finite_command_stops_the_wheels():
    plant = OmniPlant(PlantConfig(), (0, 0, 0), np.random.default_rng(0))
    np.testing.assert_array_equal(plant.step([np.nan, np.inf, 1.0, 0.0], 0.02), [0, 0, 1, 0])


def test_config_validation():
    with pytest.raises(PlantConfigError, match='slip must be in'):
        PlantConfig(slip=1.0)
    with pytest.raises(PlantConfigError, match='max_wheel_speed must be finite and > 0'):
        PlantConfig(max_wheel_speed=0.0)
    with pytest.raises(PlantConfigError, match='initial_pose must be finite'):
        OmniPlant(PlantConfig(), (0, 0), np.random.default_rng(0))


def test_a_plant_change_sets_one_field():
    from omni_robot.plant import PlantConfigError, changed_plant
    worn = changed_plant(PlantConfig(), 'plant_wheel_radius_scale', 0.8, 0.0508)
    assert worn.geometry.wheel_radius == pytest.approx(0.8 * 0.0508)
    assert changed_plant(PlantConfig(), 'slip', 0.1, 0.0508).slip == 0.1
    with pytest.raises(PlantConfigError, match='plant change field must be one of'):
        changed_plant(PlantConfig(), 'wheel_radius', 0.8, 0.0508)
