"""Diagnostic status building (no rclpy.init needed)."""

from collections import Counter

from diagnostic_msgs.msg import DiagnosticStatus

from omni_robot.diagnostics import Health, WARN, format_value, make_status, rejected_values


def test_values_are_formatted_for_humans_and_tools():
    assert format_value(0.123456789) == '0.123457'
    assert format_value(None) == 'nan'
    assert format_value(float('inf')) == 'inf'
    assert format_value(3) == '3'
    assert format_value([1.0, 2.0]) == '[1.0, 2.0]'


def test_rejected_counts_give_a_total_and_one_key_per_reason():
    values = rejected_values(Counter(non_finite=2, wrong_frame=1))
    assert values == {'rejected': 3, 'rejected.non_finite': 2, 'rejected.wrong_frame': 1}
    assert rejected_values(Counter()) == {'rejected': 0}


def test_status_carries_level_name_hardware_and_values():
    status = make_status('leader: robot', 'leader',
                         Health(WARN, 'holding still', {'state': 'holding', 'age': 0.5}))
    assert status.level == DiagnosticStatus.WARN
    assert (status.name, status.hardware_id, status.message) == ('leader: robot', 'leader',
                                                                 'holding still')
    assert [(kv.key, kv.value) for kv in status.values] == [('state', 'holding'), ('age', '0.5')]
