import math

import numpy as np
import pytest

from formation_broadcast.formation import (FormationConfigError, Offset, follower_reference,
                                           formation_error, offset_from_list, shape_offsets)


def test_leader_frame_offset_rotates_with_heading():
    pose, velocity = follower_reference((1.0, 2.0, math.pi / 2), (0.0, 0.0, 0.0),
                                        Offset(-1.0, 0.5))
    # Rotating (-1, 0.5) by 90 degrees gives (-0.5, -1).
    np.testing.assert_allclose(pose, (0.5, 1.0, math.pi / 2), atol=1e-12)
    np.testing.assert_allclose(velocity, 0.0, atol=1e-12)


def test_world_frame_offset_does_not_rotate():
    pose, velocity = follower_reference((1.0, 2.0, 1.0), (0.3, 0.1, 0.5),
                                        Offset(-1.0, 0.5, 0.2, frame='world'))
    np.testing.assert_allclose(pose, (0.0, 2.5, 1.2))
    np.testing.assert_allclose(velocity, (0.3, 0.1, 0.5))


def test_feedforward_is_the_derivative_of_the_slot():
    offset = Offset(-1.0, 0.6, 0.1)
    def leader(t):
        return np.array([np.cos(t), np.sin(2 * t), 0.3 * t]), \
            np.array([-np.sin(t), 2 * np.cos(2 * t), 0.3])
    h = 1e-6
    pose, velocity = follower_reference(*leader(1.0), offset)
    ahead, _ = follower_reference(*leader(1.0 + h), offset)
    behind, _ = follower_reference(*leader(1.0 - h), offset)
    np.testing.assert_allclose(velocity, (ahead - behind) / (2 * h), atol=1e-6)


def test_formation_error_wraps_heading():
    error = formation_error((1.0, 1.0, 3.1), (0.5, 1.5, -3.1))
    np.testing.assert_allclose(error, (0.5, -0.5, 6.2 - 2 * math.pi))


def test_shapes():
    triangle = shape_offsets('triangle', 2)
    assert triangle == {'follower_1': Offset(-1.0, 0.6), 'follower_2': Offset(-1.0, -0.6)}
    line = shape_offsets('line', 3, spacing=0.5)
    assert [o.dx for o in line.values()] == [-0.5, -1.0, -1.5]
    wedge = shape_offsets('wedge', 4)
    assert [(o.dx, o.dy) for o in wedge.values()] == [(-1, 1), (-1, -1), (-2, 2), (-2, -2)]
    polygon = shape_offsets('polygon', 3, spacing=1.0)  # a unit square with the leader at 0
    points = np.array([(0.0, 0.0)] + [(o.dx, o.dy) for o in polygon.values()])
    sides = np.linalg.norm(np.diff(np.vstack([points, points[:1]]), axis=0), axis=1)
    np.testing.assert_allclose(sides, 1.0)
    # 8 followers: a 3 x 3 grid, the leader in the middle of the front row.
    grid = shape_offsets('grid', 8, spacing=0.5)
    assert [(o.dx, o.dy) for o in grid.values()] == [
        (0.0, 0.5), (0.0, -0.5), (-0.5, 0.5), (-0.5, 0.0), (-0.5, -0.5),
        (-1.0, 0.5), (-1.0, 0.0), (-1.0, -0.5)]
    places = {(o.dx, o.dy) for o in shape_offsets('grid', 49, spacing=1.0).values()}
    assert len(places) == 49 and (0.0, 0.0) not in places  # 50 robots, 8 wide, no overlap


def test_errors_name_the_problem():
    with pytest.raises(FormationConfigError, match='triangle has 2 followers, got 3'):
        shape_offsets('triangle', 3)
    with pytest.raises(FormationConfigError, match="formation shape 'star' is not one of"):
        shape_offsets('star', 3)
    with pytest.raises(FormationConfigError, match="offset frame must be one of"):
        Offset(0.0, 0.0, frame='body')
    with pytest.raises(FormationConfigError, match='offset dx must be a finite number'):
        offset_from_list([math.nan, 0.0])
    with pytest.raises(FormationConfigError, match=r'an offset is \[dx, dy\]'):
        offset_from_list([1.0])


@pytest.mark.parametrize('frame', ['leader', 'world'])
def test_one_reference_equals_the_batched_one(frame):
    # One leader pose takes a float path; a batch takes arrays: the same numbers (cos and
    # sin of math and numpy may differ in the last bit).
    rng = np.random.default_rng(5)
    offset = Offset(-1.0, 0.6, 2.5, frame=frame)
    poses = rng.uniform(-4.0, 4.0, (50, 3))
    velocities = rng.normal(size=(50, 3))
    batch_pose, batch_velocity = follower_reference(poses, velocities, offset)
    for k in range(50):
        pose, velocity = follower_reference(poses[k], velocities[k], offset)
        assert pose.shape == velocity.shape == (3,)
        np.testing.assert_allclose(pose, batch_pose[k], rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(velocity, batch_velocity[k], rtol=1e-15, atol=1e-15)
