"""Chaos-run invariants on synthetic series: each check passes and fails where it should."""

import math

import numpy as np
import pytest

from formation_broadcast.bag_checks import (Series, check_complete, check_finite,
                                            check_recovery, check_speed, check_ticking, leader_at,
                                            leader_timeline, max_body_speed, recovery_time,
                                            slot_errors)
from formation_broadcast.chaos import first_log_after, rejoin_time, schedule, trajectory_origin
from formation_broadcast.formation import Offset


def test_max_body_speed_of_the_paper_robot():
    # Diagonal motion at delta = pi/4 uses all four wheels at full speed: v = sqrt(2) r w_max.
    assert max_body_speed(0.0508, 0.25, 30.0) == pytest.approx(math.sqrt(2) * 0.0508 * 30.0)


def line(speed, n=101, dt=0.02):
    t = np.arange(n) * dt
    return Series(t, np.column_stack([speed * t, np.zeros(n), np.zeros(n)]))


def test_speed_check_catches_a_robot_faster_than_its_wheels():
    limits = {'r': (1.0, 30.0)}
    wheels = {'r': Series(np.arange(3.0), np.full((3, 4), 30.0))}
    assert check_speed({'r': line(1.0)}, wheels, limits).passed
    fast = check_speed({'r': line(1.05)}, wheels, limits)
    assert not fast.passed and fast.details['r']['max_speed_m_s'] == pytest.approx(1.05)
    wheels['r'].values[1, 2] = 30.5
    assert not check_speed({'r': line(1.0)}, wheels, limits).passed


def test_finite_check_names_the_topics():
    result = check_finite({'/a': 0, '/b': 2})
    assert not result.passed and result.details['topics_with_non_finite'] == {'/b': 2}
    assert check_finite({'/a': 0}).passed


def test_leader_timeline_from_handover_lines():
    timeline = leader_timeline([(20.0, 'leader'), (10.0, 'f1'), (10.01, 'f1')])
    assert timeline == [(-math.inf, 'leader'), (10.0, 'f1'), (20.0, 'leader')]
    assert [leader_at(timeline, t) for t in (5.0, 15.0, 25.0)] == ['leader', 'f1', 'leader']


def test_slot_errors_follow_the_leader_of_the_moment():
    t = np.arange(0.0, 4.0, 0.05)
    still = lambda x, y: Series(t, np.tile([x, y, 0.0], (t.size, 1)))  # noqa: E731
    truth = {'leader': Series(t[t < 1.0], np.tile([2.0, 0.0, 0.0], ((t < 1.0).sum(), 1))),
             'f1': still(1.0, 0.5), 'f2': still(0.0, 0.0)}
    references = {'f1': still(1.0, 0.5), 'leader': still(2.0, 0.0)}
    offsets = {'f1': Offset(-1.0, 0.5, 0.0, 'world'), 'f2': Offset(-1.0, -0.5, 0.0, 'world')}
    timeline = [(-math.inf, 'leader'), (2.0, 'f1')]
    errors = slot_errors(truth, references, offsets, timeline, t)
    before, gap, after = t < 1.0, (t >= 1.0) & (t < 2.0), t >= 2.0
    np.testing.assert_allclose(errors['f1'][before], 0.0, atol=1e-12)
    np.testing.assert_allclose(errors['f2'][before], math.hypot(1.0, 0.5))  # slot (1, -0.5)
    assert np.all(np.isinf(errors['f1'][gap]))  # the leader is dead: no slot
    np.testing.assert_allclose(errors['f1'][after], 0.0, atol=1e-12)  # f1 leads on its reference
    np.testing.assert_allclose(errors['f2'][after], 0.0, atol=1e-12)  # f2's slot on f1 is (0, 0)
    assert np.all(np.isnan(errors['leader'][t > 1.0]))
    assert recovery_time(t, errors, 1.0, 0.05) == pytest.approx(1.0)


def test_recovery_needs_the_error_to_stay_inside_the_bound():
    t = np.arange(0.0, 10.0, 0.1)
    error = np.where(t < 3.0, 1.0, 0.0)
    error[(t > 3.45) & (t < 3.75)] = 1.0  # a relapse within the hold time starts it again
    assert recovery_time(t, {'f': error}, 1.0, 0.05) == pytest.approx(2.8, abs=1e-9)
    result = check_recovery([(1.0, 'tuner', 2.0), (1.0, 'leader', 5.0)], t, {'f': error}, 0.05)
    assert [f['passed'] for f in result.details['faults']] == [False, True]
    assert not result.passed


def test_complete_check_compares_the_bag_with_what_each_robot_published():
    times = np.arange(0.0, 10.0, 0.02)
    truth = {'r': Series(times, np.zeros((times.size, 3)))}
    said = {'r': [(1.0, 50), (9.0, 450)]}  # 400 published in (1, 9]
    result = check_complete({'/a': 4}, {'/a': 4}, truth, said)
    assert result.passed and result.details['robots']['r']['recorded'] == 400
    lossy = {'r': Series(times[::2], np.zeros((times[::2].size, 3)))}
    assert not check_complete({'/a': 4}, {'/a': 4}, lossy, said).passed
    assert not check_complete({'/a': 4}, {'/a': 3}, truth, said).passed
    assert not check_complete({'/a': 4}, {'/a': 4}, truth, {}).passed  # no report: unknown


def test_ticking_check_catches_a_stalled_robot_but_not_a_dead_one():
    truth = {'r': Series(np.array([0.0, 0.02, 0.7, 0.72]), np.zeros((4, 3)))}
    assert not check_ticking(truth, {}).passed
    assert check_ticking(truth, {'r': 0.1}).passed  # it died at 0.1 s


def test_schedule_is_seeded_and_one_kill_per_slot():
    victims = ['f1_formation', 'tuner', 'leader_trajectory']
    first = schedule(np.random.default_rng(5), victims, 3, 10.0, 8.0, 2.0)
    assert first == schedule(np.random.default_rng(5), victims, 3, 10.0, 8.0, 2.0)
    for k, (at, node) in enumerate(first):
        assert 10.0 + 8.0 * k <= at <= 12.0 + 8.0 * k and node in victims


def test_the_trajectory_origin_is_read_from_its_log(tmp_path):
    (tmp_path / 'logs').mkdir()
    assert trajectory_origin(str(tmp_path)) is None  # no log yet
    log = tmp_path / 'logs' / 'leader_trajectory.log'
    log.write_text('[INFO] [1797510698.117319878] [leader_trajectory]: publishing circle\n')
    assert trajectory_origin(str(tmp_path)) is None  # not started yet
    log.write_text(log.read_text() + '[INFO] [1797510698.248671806] [leader_trajectory]: '
                   'trajectory clock started at 1797510699.243 s (1 s from now) with 4 '
                   'subscribers (6 of the clock)\n')
    assert trajectory_origin(str(tmp_path)) == 1797510699.243


def test_rejoin_is_the_first_message_after_the_silence():
    times = np.array([0.0, 0.02, 0.04, 1.5, 1.52])
    assert rejoin_time(times, 0.03) == pytest.approx(1.47)
    assert rejoin_time(times[:3], 0.03) is None


def test_first_log_after_a_kill_is_the_restarted_processs_first_line(tmp_path):
    log = tmp_path / 'tuner.log'
    assert first_log_after(str(log), 10.0) is None  # no log
    log.write_text('[INFO] [9.500000000] [tuner]: adapting\n'
                   'standby ready (pid 42): gakf_tuner tuner\n'
                   'Traceback (most recent call last):\n'
                   '[WARN] [10.250000000] [tuner]: no gains yet\n')
    assert first_log_after(str(log), 10.0) == pytest.approx(0.25)
    assert first_log_after(str(log), 11.0) is None


def test_hop_latency_pairs_each_reference_with_the_newest_leader_broadcast():
    from formation_broadcast.hop_latency import hop_latencies, summary
    hops = hop_latencies([0.0, 0.02, 0.04], [-0.01, 0.002, 0.023, 0.041, 0.5])
    np.testing.assert_allclose(hops, [0.002, 0.003, 0.001])  # -0.01 has no leader, 0.5 holds
    assert summary(hops)['p50_ms'] == pytest.approx(2.0) and summary(hops)['count'] == 3
