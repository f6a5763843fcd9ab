"""The fuzzer's pacing: it waits for ``start_at`` and keeps its rate after late ticks."""

import json
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from formation_broadcast.fuzzer_node import MAX_BURST, FuzzerNode, messages_due


def test_one_message_is_due_per_period_from_the_start_included():
    assert messages_due(180.0, 0.0, 0) == 1
    assert messages_due(180.0, 0.1, 15) == 4  # t = 0, 1/180, ..., 18/180: 19 due
    assert messages_due(50.0, 0.1, 6) == 0  # 0.1 s = 5 periods exactly: 6 due, all sent
    assert messages_due(50.0, 0.1, 7) == 0  # never negative


def test_a_late_tick_catches_up_by_at_most_the_burst():
    assert messages_due(180.0, 1.0, 0) == MAX_BURST
    assert messages_due(180.0, 1.0, 0, max_burst=500) == 181


@pytest.mark.ros
def test_the_fuzzer_waits_for_its_start_and_keeps_its_rate(ros_context, spin, tmp_path):
    output = tmp_path / 'fuzzer.json'
    start_at = time.time() + 0.3  # the node's ROS clock is the system clock
    fuzzer = FuzzerNode(context=ros_context, parameter_overrides=[
        Parameter('rate_hz', value=100.0), Parameter('duration', value=0.5),
        Parameter('start_at', value=start_at), Parameter('output', value=str(output))])
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(fuzzer)
        assert spin(executor, lambda: fuzzer.done, 5.0)
    finally:
        executor.shutdown()
        fuzzer.destroy_node()
    counts = json.loads(output.read_text())
    assert start_at <= counts['started_s'] <= start_at + 0.1
    assert counts['last_message_s'] - counts['started_s'] < 0.5
    # 100 Hz for 0.5 s from the first message: 50 (a tick at exactly 0.5 s ends the fuzz).
    assert 49 <= counts['total'] <= 51
    assert sum(counts['sent'].values()) == counts['total']
