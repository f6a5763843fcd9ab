"""ExternalBaseCore: the robot's filter and controller without its plant; the noise restart."""

import numpy as np

from omni_robot.plant import PlantConfig
from omni_robot.robot_core import ExternalBaseCore, NoiseRestart, RobotConfig, RobotCore
from omni_robot.sensor import PoseSensor


def test_external_base_core_fed_a_robots_measurements_gives_its_commands():
    config = RobotConfig(plant=PlantConfig(motor_time_constant=0.05, wheel_speed_noise_std=0.2),
                         sensor=PoseSensor(0.01, 0.01))
    robot = RobotCore(config, np.array([0.2, -0.1, 0.3]), np.random.default_rng(4))
    external = ExternalBaseCore(config, robot.measurement)
    dt = 0.02
    for k in range(200):
        t = k * dt
        reference = np.array([np.cos(0.35 * t), np.sin(0.35 * t), 0.5])
        velocity = np.array([-0.35 * np.sin(0.35 * t), 0.35 * np.cos(0.35 * t), 0.0])
        command = external.step(robot.measurement, reference, velocity, dt, first=k == 0)
        np.testing.assert_allclose(external.filter.state, robot.filter.state, rtol=0, atol=1e-14)
        result = robot.step(reference, velocity, dt)
        np.testing.assert_allclose(command.velocity, result.velocity_command, rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(command.expected, result.expected_velocity, rtol=0,
                                   atol=1e-12)
    held = external.step(robot.measurement, None, None, dt)
    assert held.holding and not np.any(held.velocity)


def test_noise_restart_gives_one_seed_one_noise_whenever_the_robot_started():
    """Two robots of one seed, one started 37 ticks earlier, draw the same plant and sensor
    noise from the trajectory's t = 0 on once each restarts its generator there."""
    config = RobotConfig(plant=PlantConfig(wheel_speed_noise_std=0.2),
                         sensor=PoseSensor(0.01, 0.01))
    dt, origin_ns = 0.02, 10_000_000_000
    early, late = (RobotCore(config, np.zeros(3), np.random.default_rng(7)) for _ in range(2))
    restarts = [NoiseRestart(7), NoiseRestart(7)]
    for restart in restarts:
        assert restart.due(origin_ns) is None  # no origin heard yet
        restart.set_origin(origin_ns)
        restart.set_origin(origin_ns + 5)  # the first one heard is kept
    for _ in range(37):
        early.step(None, None, dt)  # holding, drawing noise before t = 0
    assert restarts[0].due(origin_ns - 1) is None
    for robot, restart in zip((early, late), restarts):
        robot.plant.pose = np.zeros(3)  # the same true start, to compare the draws alone
        robot.restart_noise(restart.due(origin_ns))
        assert restart.due(origin_ns + 20_000_000) is None  # once
    for _ in range(50):
        a, b = early.step(None, None, dt), late.step(None, None, dt)
        np.testing.assert_array_equal(a.applied_wheel_speeds, b.applied_wheel_speeds)
        np.testing.assert_array_equal(a.measurement, b.measurement)
