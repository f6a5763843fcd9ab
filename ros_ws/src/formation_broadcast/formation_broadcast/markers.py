"""What the monitor draws for a 3D viewer (Foxglove's 3D panel, RViz): pure core, numpy only.

Every shape is a list of world-frame points: a robot's footprint (a circle through its wheel
centres, radius ``L``), its heading (an arrow from the centre to the rim), the formation
polygon (leader, the followers in order, back to the leader), and a bounded trail per robot.
``monitor_node`` turns them into ``visualization_msgs/MarkerArray``.
"""

from collections import deque
import math

import numpy as np

#: Segments of a footprint circle.
FOOTPRINT_SEGMENTS = 24


def footprint(pose, radius, segments=FOOTPRINT_SEGMENTS):
    """Closed circle of ``radius`` around the robot: ``(segments + 1, 2)`` points, the first
    (and last) on the robot's heading."""
    angles = pose[2] + np.linspace(0.0, 2.0 * math.pi, segments + 1)
    return np.column_stack([pose[0] + radius * np.cos(angles),
                            pose[1] + radius * np.sin(angles)])


def heading_arrow(pose, length):
    """``(2, 2)``: the robot's centre and the point ``length`` ahead along its heading."""
    tip = (pose[0] + length * math.cos(pose[2]), pose[1] + length * math.sin(pose[2]))
    return np.array([pose[:2], tip], dtype=float)


def formation_polygon(poses):
    """Closed polygon through ``poses`` (the leader first, then the followers): ``(n + 1, 2)``."""
    points = np.array([p[:2] for p in poses], dtype=float)
    return np.vstack([points, points[:1]])


class Trail:
    """The last ``length`` positions of a robot, a new one kept only once it is ``min_step``
    from the previous (a standing robot does not fill its trail)."""

    def __init__(self, length, min_step=0.01):
        if length < 2:
            raise ValueError(f'trail length must be >= 2, got {length}')
        self._points = deque(maxlen=int(length))
        self._min_step = min_step

    def add(self, pose):
        """Append the position of ``pose`` if it moved far enough; returns whether it did."""
        point = (float(pose[0]), float(pose[1]))
        if self._points and math.dist(point, self._points[-1]) < self._min_step:
            return False
        self._points.append(point)
        return True

    def points(self):
        """``(k, 2)`` oldest first."""
        return np.array(self._points, dtype=float).reshape(-1, 2)
