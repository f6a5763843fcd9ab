"""Fault-injection link and broadcast prediction: hand-checked sequences and seeded statistics."""

import math

import numpy as np
import pytest

from formation_broadcast.link_faults import FaultyLink, LinkFaultError, LinkFaults
from formation_broadcast.prediction import BroadcastPredictor


def test_fixed_delay_delivers_each_message_exactly_late_and_in_order():
    link = FaultyLink(LinkFaults(delay_s=0.1), np.random.default_rng(0))
    for k in range(5):
        assert link.send(0.02 * k, k)
    assert link.receive(0.0999) == []
    assert link.receive(0.1) == [0]
    assert link.receive(0.1399) == [1]
    assert link.receive(1.0) == [2, 3, 4]
    assert (link.offered, link.dropped, link.delivered, link.queued) == (5, 0, 5, 0)


def test_drop_rate_matches_the_probability_and_is_reproducible():
    def dropped(seed):
        link = FaultyLink(LinkFaults(drop=0.2), np.random.default_rng(seed))
        return [not link.send(0.0, k) for k in range(20000)]
    first = dropped(3)
    assert first == dropped(3)
    assert np.mean(first) == pytest.approx(0.2, abs=0.01)  # 3.5 sigma of a binomial


def test_jitter_is_fifo_unless_reordering_is_allowed():
    def order(reorder):
        link = FaultyLink(LinkFaults(delay_s=0.05, jitter_s=0.1, reorder=reorder),
                          np.random.default_rng(1))
        for k in range(200):
            link.send(0.01 * k, k)
        return link.receive(100.0)
    fifo, shuffled = order(False), order(True)
    assert fifo == list(range(200))
    assert sorted(shuffled) == list(range(200)) and shuffled != fifo


@pytest.mark.parametrize('kwargs, message', [
    (dict(drop=1.5), 'drop must be a probability in \\[0, 1\\], got 1.5'),
    (dict(delay_s=-0.1), 'delay_s must be a finite number >= 0, got -0.1'),
    (dict(jitter_s=math.nan), 'jitter_s must be a finite number >= 0, got nan'),
])
def test_bad_fault_settings_name_the_field(kwargs, message):
    with pytest.raises(LinkFaultError, match=message):
        LinkFaults(**kwargs)


def test_inactive_faults_are_recognised():
    assert not LinkFaults().active
    assert LinkFaults(drop=0.01).active and LinkFaults(delay_s=0.01).active


def circle(t, radius=1.75, omega=0.35):
    pose = np.array([radius * math.cos(omega * t), radius * math.sin(omega * t), math.pi / 4])
    velocity = np.array([-radius * omega * math.sin(omega * t),
                         radius * omega * math.cos(omega * t), 0.0])
    return pose, velocity


def broadcast(k, dt=0.02):
    """What a robot node broadcasts at tick ``k`` on the circle: the pose at the stamp and the
    velocity it applied over the step that ended there (the chord of that step)."""
    pose, _ = circle(k * dt)
    before, _ = circle((k - 1) * dt)
    velocity = np.append((pose[:2] - before[:2]) / dt, 0.0)
    return pose, velocity, k * dt


def test_acceleration_term_cuts_the_prediction_error_on_the_circle():
    with_accel, velocity_only = BroadcastPredictor(0.3), BroadcastPredictor(0.0)
    for k in range(1, 30):
        for predictor in (with_accel, velocity_only):
            predictor.add(*broadcast(k))
    tau = 0.1
    now = 29 * 0.02 + tau
    truth_pose, truth_velocity = circle(now)
    pose_a, velocity_a = with_accel.predict(now, 0.5)
    pose_v, velocity_v = velocity_only.predict(now, 0.5)
    # Constant velocity misses a tau^2 / 2 (a = r omega^2: 1.07 mm) and turns late by the
    # velocity's half-step age (r omega tau omega dt / 2: 0.21 mm), both across track.
    r, omega, dt = 1.75, 0.35, 0.02
    expected = 0.5 * r * omega ** 2 * tau ** 2 + r * omega * tau * omega * dt / 2
    assert np.linalg.norm(pose_v[:2] - truth_pose[:2]) == pytest.approx(expected, rel=0.03)
    assert np.linalg.norm(velocity_v[:2] - truth_velocity[:2]) == pytest.approx(
        r * omega ** 2 * (tau + dt / 2), rel=0.03)
    # What is left: the fitted slope lags by half the window (0.15 s, 0.056 mm) and the
    # jerk term tau^3 r omega^3 / 6 (0.013 mm).
    assert np.linalg.norm(pose_a[:2] - truth_pose[:2]) < 0.1e-3
    assert np.linalg.norm(velocity_a[:2] - truth_velocity[:2]) < 2e-3


def test_the_broadcast_velocity_is_moved_from_mid_step_to_the_stamp(monkeypatch):
    predictor = BroadcastPredictor(0.3)
    for k in range(1, 30):
        predictor.add(*broadcast(k))
    assert predictor.half_period() == pytest.approx(0.01)
    now = 29 * 0.02 + 0.1
    truth, _ = circle(now)
    shifted = np.linalg.norm(predictor.predict(now, 0.5)[0][:2] - truth[:2])
    monkeypatch.setattr(predictor, 'half_period', lambda: 0.0)
    unshifted = np.linalg.norm(predictor.predict(now, 0.5)[0][:2] - truth[:2])
    # Without the shift the path turns omega dt / 2 late: r omega tau omega dt / 2 = 0.21 mm.
    assert unshifted == pytest.approx(0.214e-3, abs=0.06e-3)
    assert shifted < 0.1e-3 and shifted < 0.4 * unshifted  # what is left: the slope lag


def test_the_velocity_is_moved_by_half_the_last_step_of_a_jittering_broadcaster(monkeypatch):
    # Straight line, v(t) = a t: each broadcast carries the mean velocity of the step that
    # ended at its stamp; the steps jitter by +-1 ms as a loaded base's ticks do, the last
    # one 1.5 ms long.
    a = 0.5
    steps = 0.02 + np.random.default_rng(3).uniform(-0.001, 0.001, 40)
    steps[-1] = 0.0215
    stamps = 10.0 + np.cumsum(steps)
    predictor = BroadcastPredictor(0.3)
    for before, stamp in zip(stamps, stamps[1:]):
        predictor.add((0.0, 0.0, 0.0), (a * 0.5 * (before + stamp), 0.0, 0.0), stamp)
    assert predictor.half_step() == pytest.approx(0.01075)
    error = predictor.predict(stamps[-1], 0.5)[1][0] - a * stamps[-1]
    # With the median step (20.3 ms here): a (0.0215 - median) / 2 too slow, 0.3 mm/s.
    miss = a * (0.01075 - predictor.half_period())
    monkeypatch.setattr(predictor, 'half_step', predictor.half_period)
    median_error = predictor.predict(stamps[-1], 0.5)[1][0] - a * stamps[-1]
    assert median_error == pytest.approx(-miss, abs=0.01e-3) and miss > 0.25e-3
    assert abs(error) < 0.01e-3  # what is left: the slope fitted to mid-step velocities
    # After a loss the last spacing is a gap, not a step: the median's half is used.
    monkeypatch.undo()
    predictor.add((0.0, 0.0, 0.0), (a * stamps[-1], 0.0, 0.0), stamps[-1] + 0.1)
    assert predictor.half_step() == predictor.half_period()


def test_acceleration_needs_half_a_window_of_history_and_is_clipped():
    predictor = BroadcastPredictor(0.3, max_acceleration=3.0)
    predictor.add((0, 0, 0), (0.0, 0.0, 0.0), 10.0)
    predictor.add((0, 0, 0), (1.0, 0.0, 0.0), 10.02)
    predictor.add((0, 0, 0), (2.0, 0.0, 0.0), 10.04)  # 50 m/s^2 over 40 ms: too short to fit
    np.testing.assert_array_equal(predictor.acceleration(), (0.0, 0.0))
    for k in range(3, 10):
        predictor.add((0, 0, 0), (k * 1.0, 0.0, 0.0), 10.0 + 0.02 * k)
    np.testing.assert_allclose(predictor.acceleration(), (3.0, 0.0))  # 50 m/s^2 clipped


def test_predictors_of_the_same_broadcasts_fit_them_once(monkeypatch):
    # The followers of a container predict one leader from the same broadcasts: one fit for
    # all of them, equal to each one's own; other settings or another history fit anew.
    from formation_broadcast import prediction
    monkeypatch.setattr(prediction, '_SHARED_FITS', {})  # no fit of an earlier test
    fits = []
    fit = BroadcastPredictor._fit_acceleration
    monkeypatch.setattr(BroadcastPredictor, '_fit_acceleration',
                        lambda self: fits.append(self) or fit(self))
    first, second = BroadcastPredictor(0.3), BroadcastPredictor(0.3)
    clipped, faster = BroadcastPredictor(0.3, max_acceleration=0.1), BroadcastPredictor(0.3)
    for k in range(1, 30):
        pose, velocity, stamp = broadcast(k)
        for predictor in (first, second, clipped):
            predictor.add(pose, velocity, stamp)
        faster.add(pose, 2.0 * velocity, stamp)
        fits.clear()
        accelerations = [p.acceleration() for p in (first, second, clipped, faster)]
        assert fits == [first, clipped, faster]
        np.testing.assert_array_equal(accelerations[1], fit(second))
        np.testing.assert_array_equal(accelerations[2], fit(clipped))
        np.testing.assert_array_equal(accelerations[3], fit(faster))
        assert second.half_period() == first.half_period() == second._median_half_spacing()
    assert np.linalg.norm(accelerations[0]) == pytest.approx(1.75 * 0.35 ** 2, rel=0.01)
    assert np.linalg.norm(accelerations[2]) == pytest.approx(0.1)


def test_horizon_is_clipped_and_reordered_broadcasts_are_ignored():
    predictor = BroadcastPredictor(0.0)
    assert predictor.add((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 1.0)
    assert not predictor.add((5.0, 5.0, 0.0), (0.0, 0.0, 0.0), 0.9)
    assert predictor.out_of_order == 1
    pose, _ = predictor.predict(10.0, 0.4)
    np.testing.assert_allclose(pose, (0.4, 0.0, 0.0))
    pose, _ = predictor.predict(0.5, 0.4)  # a clock behind the stamp does not move it back
    np.testing.assert_allclose(pose, (0.0, 0.0, 0.0))


def test_prediction_equals_its_array_formula():
    # predict() works in floats; the same prediction written with arrays, as the module
    # docstring states it, on a jittering, accelerating, turning broadcaster past a wrap.
    from omni_robot.kinematics import predict_pose
    rng = np.random.default_rng(11)
    predictor = BroadcastPredictor(0.3)
    stamp = 5.0
    for k in range(40):
        stamp += 0.02 + rng.uniform(-0.002, 0.002)
        predictor.add((0.1 * k, -0.05 * k, 3.0 + 0.02 * k), (1.0 + 0.2 * k, rng.normal(), 0.7),
                      stamp)
        for horizon in (0.0, 0.013, 0.1, 0.7):
            pose, velocity, at = predictor.latest
            tau = min((at + horizon) - at, 0.5)
            acceleration = predictor.acceleration()
            at_stamp = velocity.copy()
            at_stamp[:2] += acceleration * predictor.half_step()
            expected_pose = predict_pose(pose, at_stamp, tau)
            expected_pose[:2] += 0.5 * acceleration * tau * tau
            expected_velocity = at_stamp.copy()
            expected_velocity[:2] += acceleration * tau
            predicted, moved = predictor.predict(at + horizon, 0.5)
            np.testing.assert_array_equal(predicted, expected_pose)
            np.testing.assert_array_equal(moved, expected_velocity)
