"""Offline (ROS-free) closed-loop simulation of one robot tracking a reference.

Uses :class:`omni_robot.robot_core.RobotCore`, the same step the ROS node runs.
"""

from dataclasses import dataclass
import math

import numpy as np

from omni_robot.plant import check_time_step


@dataclass(frozen=True)
class SimulationLog:
    """Time series of an offline run (first axis is time).

    Attributes
    ----------
    time : numpy.ndarray, shape (n,)
        Time of each sample in s (sample 0 is the start, before any step).
    true_pose, reference_pose, estimate : numpy.ndarray, shape (n, ..., 3)
    applied_wheel_speeds : numpy.ndarray, shape (n, ..., 4)
        Wheel speeds applied during the step that *ends* at each sample (zeros at 0).
    """

    time: np.ndarray
    true_pose: np.ndarray
    reference_pose: np.ndarray
    estimate: np.ndarray
    applied_wheel_speeds: np.ndarray


def simulate_tracking(core, reference, duration, dt):
    """Run ``core`` against ``reference`` for ``duration`` seconds at step ``dt``.

    Parameters
    ----------
    core : omni_robot.robot_core.RobotCore
        The robot (already at its start pose).
    reference : callable
        ``reference(t) -> (pose, velocity)``, arrays broadcastable to the core's batch.
    duration : float
        Simulated time in s.
    dt : float
        Control period in s.

    Returns
    -------
    SimulationLog
    """
    check_time_step(dt)
    steps = int(math.floor(duration / dt + 1e-9))
    pose0, _ = reference(0.0)
    batch = core.plant.pose.shape
    true_pose = np.empty((steps + 1,) + batch)
    reference_pose = np.empty_like(true_pose)
    estimate = np.empty_like(true_pose)
    wheels = np.zeros((steps + 1,) + batch[:-1] + (4,))
    true_pose[0], reference_pose[0], estimate[0] = core.plant.pose, pose0, core.filter.state
    for k in range(steps):
        ref_pose, ref_velocity = reference(k * dt)
        result = core.step(ref_pose, ref_velocity, dt)
        true_pose[k + 1], estimate[k + 1] = result.true_pose, result.estimate
        wheels[k + 1] = result.applied_wheel_speeds
        reference_pose[k + 1] = reference((k + 1) * dt)[0]
    return SimulationLog(np.arange(steps + 1) * dt, true_pose, reference_pose, estimate, wheels)
