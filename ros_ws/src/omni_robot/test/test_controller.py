import math

import numpy as np
import pytest

from omni_robot.controller import (GainError, PidTrackingController, validate_lead,
                                   validate_plant_gain)
from omni_robot.kinematics import wheel_speeds_from_velocity
from omni_robot.plant import TimeStepError

ZERO = np.zeros(3)


def make(max_wheel_speed=1e6):
    return PidTrackingController((2.0, 2.0, 2.0), (1.0, 1.0, 1.0), (0.5, 0.5, 0.5),
                                 max_wheel_speed=max_wheel_speed)


def test_hand_computed_steps():
    ctrl = make()
    out = ctrl.step((1.0, 0.0, 0.0), ZERO, ZERO, 0.1)
    # e = 1, integral = 0.1, derivative = 0 on the first step: u = -2*1 - 1*0.1 = -2.1
    np.testing.assert_allclose(out.velocity, (-2.1, 0.0, 0.0))
    np.testing.assert_allclose(out.wheel_speeds, wheel_speeds_from_velocity(0.0, (-2.1, 0, 0)))
    out = ctrl.step((0.5, 0.0, 0.0), ZERO, ZERO, 0.1)
    # e = 0.5, de = (0.5 - 1)/0.1 = -5, integral = 0.15: u = -1 - 0.15 + 2.5 = 1.35
    np.testing.assert_allclose(out.velocity, (1.35, 0.0, 0.0))
    np.testing.assert_allclose(ctrl.integral, (0.15, 0.0, 0.0))


def test_feedforward_passes_through_at_zero_error():
    ctrl = make()
    out = ctrl.step((1.0, 2.0, 0.3), (1.0, 2.0, 0.3), (0.4, -0.2, 0.1), 0.02)
    np.testing.assert_allclose(out.velocity, (0.4, -0.2, 0.1))


def test_heading_error_is_wrapped():
    ctrl = make()
    out = ctrl.step((0.0, 0.0, 3.1), (0.0, 0.0, -3.1), ZERO, 0.1)
    assert out.error[2] == pytest.approx(6.2 - 2 * np.pi)


def test_saturation_scales_all_wheels_and_holds_the_integral():
    ctrl = make(max_wheel_speed=10.0)
    out = ctrl.step((1.0, 0.0, 0.0), ZERO, ZERO, 0.1)
    # Saturated: the integral is not advanced, so u = -2 * 1 = -2 before scaling.
    # |wheel| = 2 * sqrt(0.5) / 0.0508 = 27.84 rad/s, scaled to 10 rad/s.
    scale = 10.0 / (2.0 * np.sqrt(0.5) / 0.0508)
    assert out.saturated
    np.testing.assert_allclose(out.velocity, (-2.0 * scale, 0.0, 0.0))
    np.testing.assert_allclose(np.abs(out.wheel_speeds), 10.0)
    np.testing.assert_allclose(ctrl.integral, ZERO)
    for _ in range(5):
        ctrl.step((1.0, 0.0, 0.0), ZERO, ZERO, 0.1)
    np.testing.assert_allclose(ctrl.integral, ZERO)
    # The derivative kick of the jump to e = 0.01 (de = -9.9) still saturates ...
    assert ctrl.step((0.01, 0.0, 0.0), ZERO, ZERO, 0.1).saturated
    np.testing.assert_allclose(ctrl.integral, ZERO)
    # ... then, inside the limits, the integral advances again: integral = 0.01 * 0.1.
    out = ctrl.step((0.01, 0.0, 0.0), ZERO, ZERO, 0.1)
    assert not out.saturated
    np.testing.assert_allclose(out.velocity, (-2 * 0.01 - 0.001, 0.0, 0.0))
    np.testing.assert_allclose(ctrl.integral, (0.001, 0.0, 0.0))


def test_non_finite_input_gives_zero_command_and_keeps_state():
    ctrl = make()
    ctrl.step((1.0, 0.0, 0.0), ZERO, ZERO, 0.1)
    out = ctrl.step((np.nan, 0.0, 0.0), ZERO, ZERO, 0.1)
    assert not out.valid
    np.testing.assert_array_equal(out.wheel_speeds, np.zeros(4))
    np.testing.assert_allclose(ctrl.integral, (0.1, 0.0, 0.0))
    out = ctrl.step((0.0, 0.0, 0.0), ZERO, (np.inf, 0, 0), 0.1)
    assert not out.valid
    out = ctrl.step(ZERO, ZERO, ZERO, 0.1, reference_acceleration=(0.0, np.nan, 0.0))
    assert not out.valid
    # Batched: one robot's NaN voids the step, with the batch's shape.
    out = make().step(np.zeros((2, 3)), [[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]], ZERO, 0.1)
    assert not out.valid and out.wheel_speeds.shape == (2, 4)


@pytest.mark.parametrize('dt', [0.0, -0.01, float('nan'), float('inf')])
def test_bad_dt_is_rejected(dt):
    with pytest.raises(TimeStepError, match='dt must be finite and > 0'):
        make().step(ZERO, ZERO, ZERO, dt)


def test_gain_validation_messages():
    with pytest.raises(GainError, match=r'kp must be > 0, got \[1\.0, 0\.0, 1\.0\]'):
        PidTrackingController((1, 0, 1), (0, 0, 0), (0, 0, 0))
    with pytest.raises(GainError, match='ki must be >= 0'):
        PidTrackingController((1, 1, 1), (0, -1, 0), (0, 0, 0))
    with pytest.raises(GainError, match='kd must be finite'):
        PidTrackingController((1, 1, 1), (0, 0, 0), (0, np.nan, 0))
    with pytest.raises(GainError, match=r'kp must have 3 values'):
        PidTrackingController((1, 1), (0, 0, 0), (0, 0, 0))


def test_batched_controller_equals_individual_controllers():
    rng = np.random.default_rng(5)
    kp = rng.uniform(1, 5, (4, 3))
    poses = rng.normal(size=(4, 3))
    batch = PidTrackingController(kp, np.ones((4, 3)), 0.1 * np.ones((4, 3)),
                                  max_wheel_speed=15.0, batch_shape=(4,))
    out = batch.step(poses, ZERO, ZERO, 0.02)
    for i in range(4):
        single = PidTrackingController(kp[i], (1, 1, 1), (0.1, 0.1, 0.1), max_wheel_speed=15.0)
        np.testing.assert_allclose(single.step(poses[i], ZERO, ZERO, 0.02).velocity,
                                   out.velocity[i])


@pytest.mark.parametrize('value, message', [
    ((0.5, math.nan, 1.0), r"plant_gain must be 3 finite values, got \[0.5, nan, 1.0\]"),
    ((0.5, math.inf, 1.0), r"plant_gain must be 3 finite values, got \[0.5, inf, 1.0\]"),
    ((0.5, 1.0), r"plant_gain must be 3 finite values, got \[0.5, 1.0\]"),
    ((0.05, 1.0, 1.0), r"plant_gain must be in \[0.1, 10.0\], got \[0.05, 1.0, 1.0\]"),
    ((1.0, 1.0, 10.5), r"plant_gain must be in \[0.1, 10.0\], got \[1.0, 1.0, 10.5\]")])
def test_a_plant_gain_is_three_finite_values_in_range(value, message):
    with pytest.raises(GainError, match=message):
        validate_plant_gain(value)


def test_a_valid_plant_gain_or_lead_comes_back_as_floats():
    np.testing.assert_array_equal(validate_plant_gain([1, 0.1, 10]), [1.0, 0.1, 10.0])
    assert validate_lead((0, 0, 1)).dtype == float
    np.testing.assert_array_equal(validate_plant_gain(np.full((2, 3), 2.0)), np.full((2, 3), 2.0))
