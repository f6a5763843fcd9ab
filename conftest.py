"""Shared pytest fixtures: an isolated ROS domain per test process and a private rclpy Context.

Rules of the project's ROS tests: each test owns a ``Context`` and an executor,
spins with bounded ``spin_once`` loops (never sleeps standing in for waits) and
tears down in ``finally``.
"""

import os
import time

import pytest

# One DDS domain per test process, so concurrent test runs never hear each other.
os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 200)
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def ros_context():
    """A private, initialised ``rclpy.Context``; shut down after the test."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        yield context
    finally:
        context.try_shutdown()


def spin_until(executor, condition, timeout_s, step_s=0.01):
    """Spin ``executor`` until ``condition()`` is true or ``timeout_s`` passes.

    Returns
    -------
    bool
        Whether the condition became true.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=step_s)
    return condition()


@pytest.fixture
def spin():
    """The :func:`spin_until` helper as a fixture."""
    return spin_until


@pytest.fixture
def sharing():
    """Nodes created in the test share as in a container (:mod:`omni_robot.sharing`)."""
    from omni_robot.sharing import share_in_container
    share_in_container()
    try:
        yield
    finally:
        share_in_container(False)
