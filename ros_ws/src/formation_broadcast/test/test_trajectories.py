import math

import numpy as np
import pytest

from formation_broadcast.trajectories import (Circle, Daisy, FigureEight, Line,
                                              TrajectoryConfigError, Waypoints,
                                              trajectory_from_config)

TRAJECTORIES = [Circle(), Daisy(), Daisy(b=1.3, center=(0.5, -0.2)), Line(direction=0.4),
                FigureEight(), Waypoints([[0, 0, 0], [1, 0, 0.5], [1, 2, -3.0]], speed=0.5)]


@pytest.mark.parametrize('trajectory', TRAJECTORIES, ids=lambda t: type(t).__name__)
def test_analytic_velocity_matches_numerical_derivative(trajectory):
    t = np.linspace(0.05, 30.0, 600)
    h = 1e-5
    pose, velocity = trajectory.sample(t)
    ahead, _ = trajectory.sample(t + h)
    behind, _ = trajectory.sample(t - h)
    numeric = (ahead - behind) / (2 * h)
    numeric[:, 2] = (np.pi - np.mod(np.pi - (ahead[:, 2] - behind[:, 2]), 2 * np.pi)) / (2 * h)
    np.testing.assert_allclose(velocity, numeric, atol=1e-5)
    assert pose.shape == velocity.shape == (600, 3)


def test_paper_circle_values():
    pose, velocity = Circle().sample(0.0)
    np.testing.assert_allclose(pose, (1.75, 0.0, math.pi / 4))
    np.testing.assert_allclose(velocity, (0.0, 1.75 * 0.35, 0.0))


def test_paper_daisy_radius_has_three_petals():
    t = np.linspace(0, 2 * np.pi / 0.35, 3001)
    pose, _ = Daisy().sample(t)
    rho = np.hypot(pose[:, 0], pose[:, 1])
    assert rho.max() == pytest.approx(0.6 + 0.42)
    assert rho.min() == pytest.approx(0.6 - 0.42, abs=1e-6)
    peaks = np.flatnonzero((rho[1:-1] > rho[:-2]) & (rho[1:-1] > rho[2:]))
    assert len(peaks) == 2  # t = 0 and the end are the third petal, at the ends


def test_waypoints_stop_at_each_point_and_hold_at_the_end():
    w = Waypoints([[0, 0, 0], [2, 0, 0]], speed=0.5)
    assert w.durations[0] == pytest.approx(1.875 * 4.0)
    pose, velocity = w.sample(np.array([0.0, w.durations[0] / 2, 100.0]))
    np.testing.assert_allclose(pose[:, 0], [0.0, 1.0, 2.0])
    np.testing.assert_allclose(velocity[[0, 2]], 0.0)
    assert velocity[1, 0] == pytest.approx(0.5)  # peak speed at mid-segment


def test_config_round_trip_and_errors():
    circle = trajectory_from_config({'type': 'circle', 'radius': 2.0, 'center': [1, 1]})
    assert circle == Circle(radius=2.0, center=(1, 1))
    with pytest.raises(TrajectoryConfigError, match=r"trajectory.type 'spiral' is not one of"):
        trajectory_from_config({'type': 'spiral'})
    with pytest.raises(TrajectoryConfigError, match=r'trajectory.radius must be finite'):
        trajectory_from_config({'type': 'circle', 'radius': float('nan')})
    with pytest.raises(TrajectoryConfigError, match=r"unexpected keyword argument 'radiu'"):
        trajectory_from_config({'type': 'circle', 'radiu': 1.0})
    with pytest.raises(TrajectoryConfigError, match='at least 2'):
        trajectory_from_config({'type': 'waypoints', 'points': [[0, 0, 0]]})
