"""ExternalBaseCore: the robot's filter and controller without its plant."""

import numpy as np

from omni_robot.plant import PlantConfig
from omni_robot.robot_core import ExternalBaseCore, RobotConfig, RobotCore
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
