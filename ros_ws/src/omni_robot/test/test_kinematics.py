import math

import numpy as np
import pytest

from omni_robot.kinematics import (GeometryError, OmniGeometry, velocity_from_wheel_speeds,
                                   wheel_matrix, wheel_matrix_pinv, wheel_speeds_from_velocity,
                                   wrap_angle)

R = 0.0508
S = math.sqrt(0.5)


def test_pinv_is_left_inverse_for_many_headings():
    theta = np.linspace(-4 * np.pi, 4 * np.pi, 1001)
    product = wheel_matrix_pinv(theta) @ wheel_matrix(theta)
    np.testing.assert_allclose(product, np.broadcast_to(np.eye(3), product.shape), atol=1e-12)


def test_pinv_matches_moore_penrose():
    theta = 0.7
    np.testing.assert_allclose(wheel_matrix_pinv(theta), np.linalg.pinv(wheel_matrix(theta)),
                               atol=1e-12)


def test_scalar_shapes():
    assert wheel_matrix(0.0).shape == (4, 3)
    assert wheel_matrix_pinv(0.0).shape == (3, 4)
    assert wheel_matrix(np.zeros((5, 2))).shape == (5, 2, 4, 3)


@pytest.mark.parametrize('velocity, linear', [
    ((1.0, 0.0, 0.0), (-S, -S, S, S)),
    ((0.0, 1.0, 0.0), (S, -S, -S, S)),
    ((0.0, 0.0, 1.0), (0.25, 0.25, 0.25, 0.25)),
])
def test_pure_motions_give_the_paper_wheel_pattern(velocity, linear):
    omega = wheel_speeds_from_velocity(0.0, velocity)
    np.testing.assert_allclose(omega, np.array(linear) / R, atol=1e-12)


def test_heading_rotates_the_pattern():
    # At theta = pi/2 a world-frame +y motion is a body-frame +x motion.
    np.testing.assert_allclose(wheel_speeds_from_velocity(np.pi / 2, (0.0, 1.0, 0.0)),
                               wheel_speeds_from_velocity(0.0, (1.0, 0.0, 0.0)), atol=1e-12)


def test_round_trip_velocity():
    rng = np.random.default_rng(3)
    theta = rng.uniform(-np.pi, np.pi, 50)
    velocity = rng.normal(size=(50, 3))
    back = velocity_from_wheel_speeds(theta, wheel_speeds_from_velocity(theta, velocity))
    np.testing.assert_allclose(back, velocity, atol=1e-12)


def test_wrap_angle():
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(1.5 * np.pi) == pytest.approx(-0.5 * np.pi)
    np.testing.assert_allclose(wrap_angle([0.1, 2 * np.pi + 0.1]), [0.1, 0.1])


def test_wrap_angle_of_one_angle_is_the_arrays_bit_for_bit():
    # One angle (a float or a 0-d array, as error[..., 2] of one pose) takes the math path;
    # it must give what the numpy path gives in a batch, to the last bit.
    angles = np.random.default_rng(11).uniform(-50.0, 50.0, 2000)
    angles[:4] = (np.pi, -np.pi, 3 * np.pi, 0.0)
    batch = wrap_angle(angles)
    assert [wrap_angle(float(a)) for a in angles] == batch.tolist()
    assert [wrap_angle(np.array(a)) for a in angles] == batch.tolist()
    assert isinstance(wrap_angle(np.array(1.0)), float)


def test_geometry_rejects_nonphysical_values():
    with pytest.raises(GeometryError, match=r'wheel_radius must be finite and > 0, got -1\.0'):
        OmniGeometry(wheel_radius=-1.0)
    with pytest.raises(GeometryError, match='half_length'):
        OmniGeometry(half_length=float('nan'))


def test_compose_and_relative_pose_are_inverses():
    from omni_robot.kinematics import compose_pose, relative_pose
    origin = np.array([1.0, 2.0, np.pi / 2])
    np.testing.assert_allclose(compose_pose(origin, [1.0, 0.0, 0.1]), [1.0, 3.0, np.pi / 2 + 0.1],
                               atol=1e-12)
    pose = np.array([-0.4, 0.7, 3.0])
    np.testing.assert_allclose(compose_pose(origin, relative_pose(origin, pose)), pose,
                               atol=1e-12)
    np.testing.assert_allclose(relative_pose(origin, origin), 0.0, atol=1e-12)


def test_peak_wheel_speed_is_the_largest_of_the_four():
    from omni_robot.kinematics import peak_wheel_speed
    rng = np.random.default_rng(4)
    geometry = OmniGeometry(wheel_radius=0.06, half_length=0.3, delta=0.7)
    for theta, velocity in zip(rng.uniform(-4.0, 4.0, 200), rng.normal(size=(200, 3))):
        expected = np.max(np.abs(wheel_speeds_from_velocity(theta, velocity, geometry)))
        assert peak_wheel_speed(theta, velocity, geometry) == pytest.approx(expected,
                                                                            rel=1e-13)
    # Pure x at theta = 0 on the paper's robot: every wheel at |sin(pi/4)| / r.
    assert peak_wheel_speed(0.0, (1.0, 0.0, 0.0)) == pytest.approx(S / R, rel=1e-15)
