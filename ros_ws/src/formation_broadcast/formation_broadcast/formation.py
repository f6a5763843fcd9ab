"""Broadcast leader-follower formation geometry (paper §3.3).

Pure core (numpy only). A follower's reference is the leader's pose composed
with the follower's offset, ``s_f_r = s_L (+) d``, with the feedforward
velocity differentiated analytically from the leader's broadcast twist; the
formation error is ``s_f - s_f_r`` (heading wrapped).

Offsets ``d = (dx, dy, dtheta)`` are given either in the leader's frame
(rotated by the leader's heading) or in the world frame.
"""

from dataclasses import dataclass
import math

import numpy as np

from omni_robot.kinematics import wrap_angle

FRAMES = ('leader', 'world')


class FormationConfigError(ValueError):
    """Raised for an invalid offset, frame or shape description."""


@dataclass(frozen=True)
class Offset:
    """A follower's place relative to the leader.

    Parameters
    ----------
    dx, dy : float
        Position offset in m.
    dtheta : float
        Heading offset in rad.
    frame : str
        ``'leader'`` (rotates with the leader's heading) or ``'world'``.
    """

    dx: float
    dy: float
    dtheta: float = 0.0
    frame: str = 'leader'

    def __post_init__(self):
        if self.frame not in FRAMES:
            raise FormationConfigError(f'offset frame must be one of {FRAMES}, got {self.frame!r}')
        for name in ('dx', 'dy', 'dtheta'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise FormationConfigError(f'offset {name} must be a finite number, got {value!r}')


def offset_from_list(values, frame='leader'):
    """:class:`Offset` from ``[dx, dy]`` or ``[dx, dy, dtheta]``."""
    values = list(values)
    if len(values) not in (2, 3):
        raise FormationConfigError(f'an offset is [dx, dy] or [dx, dy, dtheta], got {values!r}')
    return Offset(*[float(v) for v in values], frame=frame)


def follower_reference(leader_pose, leader_velocity, offset):
    """Reference pose and feedforward velocity of a follower: ``s_L (+) d``.

    Parameters
    ----------
    leader_pose, leader_velocity : array_like, shape (..., 3)
        Leader pose and world-frame velocity (from its broadcast).
    offset : Offset

    Returns
    -------
    tuple of numpy.ndarray
        ``(pose, velocity)``, each shape (..., 3).
    """
    leader_pose = np.asarray(leader_pose, dtype=float)
    leader_velocity = np.asarray(leader_velocity, dtype=float)
    if leader_pose.shape == (3,) and leader_velocity.shape == (3,):
        return _one_follower_reference(leader_pose.tolist(), leader_velocity.tolist(), offset)
    pose = leader_pose.copy()
    velocity = leader_velocity.copy()
    if offset.frame == 'leader':
        c, s = np.cos(leader_pose[..., 2]), np.sin(leader_pose[..., 2])
        pose[..., 0] += c * offset.dx - s * offset.dy
        pose[..., 1] += s * offset.dx + c * offset.dy
        # d/dt R(theta) d = theta_dot * (-s dx - c dy, c dx - s dy)
        rate = leader_velocity[..., 2]
        velocity[..., 0] += rate * (-s * offset.dx - c * offset.dy)
        velocity[..., 1] += rate * (c * offset.dx - s * offset.dy)
    else:
        pose[..., 0] += offset.dx
        pose[..., 1] += offset.dy
    pose[..., 2] = wrap_angle(pose[..., 2] + offset.dtheta)
    return pose, velocity


def _one_follower_reference(leader_pose, leader_velocity, offset):
    """:func:`follower_reference` of one leader pose, in floats (every follower's every
    tick: three-element arrays cost several times the arithmetic)."""
    x, y, heading = leader_pose
    vx, vy, rate = leader_velocity
    if offset.frame == 'leader':
        c, s = math.cos(heading), math.sin(heading)
        x += c * offset.dx - s * offset.dy
        y += s * offset.dx + c * offset.dy
        vx += rate * (-s * offset.dx - c * offset.dy)
        vy += rate * (c * offset.dx - s * offset.dy)
    else:
        x += offset.dx
        y += offset.dy
    return (np.array([x, y, wrap_angle(heading + offset.dtheta)]), np.array([vx, vy, rate]))


def formation_error(follower_pose, reference_pose):
    """``s_f - s_f_r`` with the heading wrapped; shape (..., 3)."""
    error = np.asarray(follower_pose, dtype=float) - np.asarray(reference_pose, dtype=float)
    error[..., 2] = wrap_angle(error[..., 2])
    return error


def follower_names(count):
    """``['follower_1', ..., 'follower_<count>']``."""
    return [f'follower_{k}' for k in range(1, count + 1)]


def shape_offsets(shape, count, spacing=1.0):
    """Leader-frame offsets of ``count`` followers for a named shape.

    Parameters
    ----------
    shape : str
        ``'triangle'`` (2 followers, the default isosceles triangle: 1.0 m behind,
        0.6 m to each side), ``'line'`` (single file behind the leader),
        ``'wedge'`` (a V opening backwards, 45 degrees), ``'polygon'`` (all
        robots on a regular polygon of side ``spacing``, the leader at one vertex) or
        ``'grid'`` (all robots on a square-ish grid of pitch ``spacing``,
        ``ceil(sqrt(count + 1))`` wide, the leader in the middle of the front row, the
        followers filling the other places row by row, left to right).
    count : int
        Number of followers.
    spacing : float
        Distance scale in m.

    Returns
    -------
    dict
        ``{follower_name: Offset}``.
    """
    if not (isinstance(count, int) and count >= 1):
        raise FormationConfigError(f'formation needs at least 1 follower, got {count!r}')
    if not (math.isfinite(spacing) and spacing > 0):
        raise FormationConfigError(f'formation spacing must be > 0, got {spacing!r}')
    names = follower_names(count)
    if shape == 'triangle':
        if count != 2:
            raise FormationConfigError(f'triangle has 2 followers, got {count}')
        points = [(-1.0 * spacing, 0.6 * spacing), (-1.0 * spacing, -0.6 * spacing)]
    elif shape == 'line':
        points = [(-k * spacing, 0.0) for k in range(1, count + 1)]
    elif shape == 'wedge':
        points = [(-((k + 1) // 2) * spacing, ((k + 1) // 2) * spacing * (1 if k % 2 else -1))
                  for k in range(1, count + 1)]
    elif shape == 'polygon':
        sides = count + 1
        circumradius = spacing / (2 * math.sin(math.pi / sides))
        # Leader at angle 0 on the circle; the centre is behind it on the x axis.
        points = [(circumradius * (math.cos(2 * math.pi * k / sides) - 1.0),
                   circumradius * math.sin(2 * math.pi * k / sides)) for k in range(1, sides)]
    elif shape == 'grid':
        columns = math.ceil(math.sqrt(count + 1))
        leader_column = (columns - 1) // 2
        places = [(row, column) for row in range(count // columns + 2)
                  for column in range(columns) if (row, column) != (0, leader_column)]
        points = [(-row * spacing, (leader_column - column) * spacing)
                  for row, column in places[:count]]
    else:
        raise FormationConfigError(f"formation shape {shape!r} is not one of "
                                   "'triangle', 'line', 'wedge', 'polygon', 'grid', 'explicit'")
    return {name: Offset(dx, dy) for name, (dx, dy) in zip(names, points)}


def virtual_leader(pose, velocity, offset):
    """The leader pose and velocity that put a robot at ``pose`` in its ``offset`` slot: the
    inverse of :func:`follower_reference` (``s_L = s (-) d``), for a consensus on the leader
    every robot's state implies.

    Parameters
    ----------
    pose, velocity : array_like, shape (..., 3)
        The robot's pose and world-frame velocity.
    offset : Offset

    Returns
    -------
    tuple of numpy.ndarray
        ``(pose, velocity)`` of the virtual leader, each shape (..., 3).
    """
    pose = np.asarray(pose, dtype=float).copy()
    pose[..., 2] = wrap_angle(pose[..., 2] - offset.dtheta)
    back = Offset(-offset.dx, -offset.dy, 0.0, offset.frame)
    # With the leader's heading restored, R(theta_L) is the rotation the slot was built with.
    return follower_reference(pose, velocity, back)
