"""Plausibility gate: hand-computed accept/refuse cases, acquisition, forged streams."""

import math

import numpy as np
import pytest

from omni_robot.plausibility import GateSettings, PlausibilityGate

SETTINGS = GateSettings(speed_limit=2.0, rate_limit=5.0, position_margin=0.05,
                        heading_margin=0.1, covariance_sigmas=3.0, max_covariance_margin=0.1,
                        future_tolerance_s=0.05, reacquire_count=3, track_timeout_s=0.5)
STILL = np.zeros(3)
DT = 0.02


def acquired_gate(pose=(0.0, 0.0, 0.0), velocity=(1.0, 0.0, 0.0), t0=10.0):
    """A gate that acquired ``robot`` from three consistent messages ending at ``t0``."""
    gate = PlausibilityGate(SETTINGS)
    pose, velocity = np.array(pose), np.array(velocity)
    for k in (-2, -1, 0):
        verdict = gate.check('robot', t0 + k * DT, pose + velocity * k * DT, velocity,
                             now_s=t0 + k * DT)
    assert verdict.accepted and verdict.acquired
    return gate


def test_acquisition_needs_k_consistent_messages():
    gate = PlausibilityGate(SETTINGS)
    verdicts = [gate.check('robot', 1.0 + k * DT, [0.02 * k, 0.0, 0.0], [1.0, 0.0, 0.0],
                           now_s=1.0 + k * DT) for k in range(4)]
    assert [v.accepted for v in verdicts] == [False, False, True, True]
    assert [v.reason for v in verdicts[:2]] == ['acquiring', 'acquiring']
    assert verdicts[2].acquired and not verdicts[3].acquired
    assert [e[0] for e in verdicts[2].earlier] == pytest.approx([1.0, 1.0 + DT])
    np.testing.assert_allclose(verdicts[2].earlier[1][1], [0.02, 0.0, 0.0])
    assert gate.stamp('robot') == pytest.approx(1.0 + 3 * DT)
    assert gate.acquisitions['robot'] == 1


def test_radius_is_speed_times_dt_plus_margin():
    # Track at x = 0 moving 1 m/s; after 0.02 s expected at x = 0.02; radius 2 * 0.02 + 0.05.
    inside = acquired_gate()
    assert inside.check('robot', 10.02, [0.02 + 0.0899, 0.0, 0.0], [1.0, 0.0, 0.0], 10.02).accepted
    outside = acquired_gate()
    verdict = outside.check('robot', 10.02, [0.02 + 0.0901, 0.0, 0.0], [1.0, 0.0, 0.0], 10.02)
    assert (verdict.accepted, verdict.reason) == (False, 'implausible_jump')


def test_covariance_widens_the_margin_up_to_its_cap():
    # sigma 0.01 m adds 3 * 0.01 = 0.03 m; sigma 1 m adds only the 0.1 m cap.
    assert acquired_gate().check('robot', 10.02, [0.02 + 0.119, 0, 0], [1, 0, 0], 10.02,
                                 position_sigma=0.01).accepted
    assert not acquired_gate().check('robot', 10.02, [0.02 + 0.121, 0, 0], [1, 0, 0], 10.02,
                                     position_sigma=0.01).accepted
    assert not acquired_gate().check('robot', 10.02, [0.02 + 0.191, 0, 0], [1, 0, 0], 10.02,
                                     position_sigma=1.0).accepted


def test_heading_jump_is_refused():
    # Turn budget 5 rad/s * 0.02 s + 0.1 rad = 0.2 rad.
    assert acquired_gate().check('robot', 10.02, [0.02, 0, 0.19], [1, 0, 0], 10.02).accepted
    verdict = acquired_gate().check('robot', 10.02, [0.02, 0, 0.21], [1, 0, 0], 10.02)
    assert verdict.reason == 'implausible_jump'


@pytest.mark.parametrize('stamp, velocity, reason', [
    (0.0, [1.0, 0.0, 0.0], 'zero_stamp'),
    (10.02 + 0.051, [1.0, 0.0, 0.0], 'future_stamp'),
    (10.02, [1.5, 1.5, 0.0], 'implausible_velocity'),   # 2.12 m/s > 2
    (10.02, [1.0, 0.0, 5.1], 'implausible_velocity'),
    (10.0, [1.0, 0.0, 0.0], 'out_of_order'),             # same stamp as the track
    (9.99, [1.0, 0.0, 0.0], 'out_of_order'),
])
def test_refusals_name_their_reason(stamp, velocity, reason):
    gate = acquired_gate()
    verdict = gate.check('robot', stamp, [0.02, 0.0, 0.0], velocity, now_s=10.02)
    assert (verdict.accepted, verdict.reason) == (False, reason)
    assert gate.rejected[reason] == 1
    assert gate.stamp('robot') == 10.0  # the track did not move


def test_a_future_stamp_cannot_blind_the_receiver():
    gate = acquired_gate()
    assert not gate.check('robot', 1e6, [0.0, 0.0, 0.0], STILL, now_s=10.01).accepted
    assert gate.check('robot', 10.02, [0.02, 0.0, 0.0], [1.0, 0.0, 0.0], 10.02).accepted


def test_genuine_jump_is_reacquired_after_k_messages():
    # A relocalisation: from 10.02 on the robot reports 3 m away, consistently.
    gate = acquired_gate()
    verdicts = [gate.check('robot', 10.0 + k * DT, [3.0 + 0.02 * k, 0.0, 0.0], [1.0, 0.0, 0.0],
                           now_s=10.0 + k * DT) for k in (1, 2, 3, 4)]
    assert [v.accepted for v in verdicts] == [False, False, True, True]
    assert verdicts[0].reason == 'implausible_jump' and verdicts[2].acquired


def test_clock_jumped_back_is_reacquired():
    gate = acquired_gate(t0=100.0)
    verdicts = [gate.check('robot', 1.0 + k * DT, [0.02 * k, 0.0, 0.0], [1.0, 0.0, 0.0],
                           now_s=1.0 + k * DT) for k in range(3)]
    assert [v.accepted for v in verdicts] == [False, False, True]
    assert verdicts[0].reason == 'acquiring'


def test_consistent_forgery_cannot_take_over_a_talking_sender():
    # The genuine robot at x = 0.02 k, a forger 3 m away on a consistent path, interleaved.
    gate = acquired_gate()
    for k in range(1, 30):
        t = 10.0 + k * DT
        genuine = gate.check('robot', t, [0.02 * k, 0.0, 0.0], [1.0, 0.0, 0.0], now_s=t)
        forged = gate.check('robot', t + 0.005, [3.0 + 0.02 * k, 0.0, 0.0], [1.0, 0.0, 0.0],
                            now_s=t + 0.005)
        assert genuine.accepted and not forged.accepted
    assert gate.acquisitions['robot'] == 1


def test_forged_stream_does_not_refresh_a_dead_sender():
    # The sender falls silent at 10 s; random far poses keep naming it for 2 s.
    rng = np.random.default_rng(3)
    gate = acquired_gate()
    refused_before = sum(gate.rejected.values())
    for k in range(1, 301):
        t = 10.0 + k * 2.0 / 300
        pose = [*rng.uniform(-50.0, 50.0, 2), rng.uniform(-math.pi, math.pi)]
        velocity = [*rng.uniform(-1.0, 1.0, 2), rng.uniform(-3.0, 3.0)]
        assert not gate.check('robot', t, pose, velocity, now_s=t).accepted
    assert gate.stamp('robot') == 10.0
    assert gate.rejected['implausible_jump'] + gate.rejected['acquiring'] == refused_before + 300


def test_lost_track_needs_reacquisition():
    # Silent for 0.6 s > track_timeout: even a pose on the extrapolated path is re-acquired.
    gate = acquired_gate()
    verdict = gate.check('robot', 10.6, [0.6, 0.0, 0.0], [1.0, 0.0, 0.0], now_s=10.6)
    assert (verdict.accepted, verdict.reason) == (False, 'acquiring')


@pytest.mark.parametrize('field, value, message', [
    ('speed_limit', 0.0, 'gate speed_limit must be finite and > 0, got 0.0'),
    ('position_margin', -1.0, 'gate position_margin must be finite and >= 0, got -1.0'),
    ('reacquire_count', 0, 'gate reacquire_count must be an integer >= 1, got 0'),
    ('track_timeout_s', math.nan, 'gate track_timeout_s must be finite and > 0, got nan'),
])
def test_settings_are_validated(field, value, message):
    with pytest.raises(ValueError) as error:
        GateSettings(**{field: value})
    assert str(error.value) == message


def test_clock_jump_detector_reports_backward_jumps_only():
    from omni_robot.sim_time import ClockJumpDetector, clock_started
    detector = ClockJumpDetector(tolerance_s=0.5)
    assert [detector.jumped_back(t) for t in (10.0, 10.02, 9.7, 12.0, 10.0)] == \
        [0.0, 0.0, 0.0, 0.0, 2.0]
    assert detector.jumps == 1
    assert not clock_started(0) and clock_started(1)
