"""The robust law's options, each on a hand-computed case (docs/ALGORITHMS.md, "Robust adaptation")."""

from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner.adapter import AdaptationSettings, AdapterError, GainAdapter, dead_zone
from gakf_tuner.artifact import load_artifact
from gakf_tuner.controller_study import PLANTS, SCENARIOS
from gakf_tuner.formation_sim import FormationCase, simulate_formation
from gakf_tuner.rbf import RBFNetwork, TrainingSettings
from gakf_tuner.training import Encoding
from gakf_tuner.tuner_node import default_artifact
from omni_robot.controller import (GainError, PidTrackingController,
                                   acceleration_between_references, reference_acceleration)


def adapter(**adaptation):
    encoding = Encoding(adaptation=AdaptationSettings(identification='gain', **adaptation))
    params = encoding.decode(encoding.random(np.random.default_rng(0), 1)[0])
    params = replace(params, kp=np.full(3, 2.0), ki=np.zeros(3), kd=np.zeros(3),
                     eta_gains=np.array([10.0, 0.0, 0.0]))
    a = GainAdapter(params)
    a.gains = np.stack([np.full(3, 3.0), np.zeros(3), np.zeros(3)])  # K_P moved to 3
    a.previous_error = np.full(3, 0.02)
    return a


def test_dead_zone_removes_the_smallest_width():
    np.testing.assert_allclose(dead_zone(np.array([0.01, -0.01, 0.003, -0.004]), 0.004),
                               [0.006, -0.006, 0.0, 0.0])


def test_one_gain_step_with_every_option():
    a = adapter(dead_zone=0.004, leakage=0.5, increment_penalty=0.1)
    a._gain_step(np.full(3, 0.01), np.full(3, 0.8), np.full(3, 0.02), dt=0.02)
    # drive = 0.006 * 0.8 - 0.1 * 0.02 = 0.0028; eta * drive * eps(k-1) = 10 * 0.0028 * 0.02
    # = 5.6e-4; leakage 0.5 * 0.02 * (3 - 2) = 0.01: K_P = 3 + 5.6e-4 - 0.01.
    np.testing.assert_allclose(a.kp, 2.99056, rtol=1e-12)


@pytest.mark.parametrize('option, expected', [
    ({}, 3.0016),                                     # the paper's law: 10 * 0.01 * 0.8 * 0.02
    ({'dead_zone': 0.004}, 3.00096),                  # 10 * 0.006 * 0.8 * 0.02
    ({'increment_penalty': 0.1}, 3.0012),             # 10 * (0.008 - 0.002) * 0.02
    ({'leakage': 0.5}, 3.0016 - 0.01),                # 0.5 * 0.02 * (3 - 2)
])
def test_each_option_alone(option, expected):
    a = adapter(**option)
    a._gain_step(np.full(3, 0.01), np.full(3, 0.8), np.full(3, 0.02), dt=0.02)
    np.testing.assert_allclose(a.kp, expected, rtol=1e-12)


def test_noise_alone_lowers_k_p_with_the_increment_penalty():
    """White noise on the error: the penalty's ``-lambda du eps(k-1)`` has a negative mean,
    since ``du`` carries ``-K_P eps(k-1)``; the paper's term ``eps(k) J eps(k-1)`` has mean 0."""
    errors = np.random.default_rng(2).normal(0.0, 0.005, (2000, 3))
    a = adapter(increment_penalty=0.5)
    for k in range(2, len(errors)):
        a.previous_error = errors[k - 1]
        a._gain_step(errors[k], np.full(3, 0.8), a.kp * (errors[k - 1] - errors[k - 2]), dt=0.02)
    assert np.all(a.kp < 2.5)  # from 3


def test_gain_model_identifies_a_plant_gain():
    network = RBFNetwork(np.zeros((5, 3)), np.full(5, 3.0), np.zeros(5),
                         TrainingSettings(kf_process_noise=1e-7, kf_measurement_noise=0.1))
    rng = np.random.default_rng(1)
    for _ in range(3000):
        u = rng.uniform(-0.6, 0.6)
        network.train(np.array([u, 0.8 * u, u]), 0.8 * u + rng.normal(0, 0.1), regressor=u)
    assert network.gain(np.array([0.3, 0.3, 0.3])) == pytest.approx(0.8, abs=0.02)


def test_the_controller_divides_its_command_by_the_plant_gain():
    controller = PidTrackingController((2.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    controller.set_plant_gain((0.8, 0.8, 1.0))
    out = controller.step((0.1, 0.0, 0.0), (0.0, 0.0, 0.0), (0.5, 0.0, 0.0), 0.02)
    np.testing.assert_allclose(out.velocity, ((0.5 - 0.2) / 0.8, 0.0, 0.0))
    np.testing.assert_allclose(out.expected_velocity, (0.3, 0.0, 0.0))
    with pytest.raises(GainError, match=r'plant_gain must be in \[0.1, 10.0\]'):
        controller.set_plant_gain((0.0, 1.0, 1.0))


@pytest.mark.parametrize('settings, message', [
    ({'dead_zone': -0.001}, 'adaptation.dead_zone must be finite and >= 0'),
    ({'leakage': -1.0}, 'adaptation.leakage must be finite and >= 0'),
    ({'increment_penalty': np.nan}, 'adaptation.increment_penalty must be finite'),
    ({'identification': 'jacobian'}, 'adaptation.identification must be one of'),
    ({'feedforward_correction': True}, "feedforward_correction needs identification 'gain'"),
    ({'identification': 'gain', 'plant_gain_bounds': (1.2, 2.0)}, 'plant_gain_bounds'),
    ({'lead_rate': -1.0}, 'adaptation.lead_rate must be finite and >= 0'),
    ({'lead_bounds': (0.2, 0.1)}, r'adaptation.lead_bounds must satisfy 0 <= lo <= hi <= 1'),
    ({'initial_lead': 0.5}, r'adaptation.initial_lead 0.5 outside adaptation.lead_bounds'),
    ({'noise_scale': -0.004}, 'adaptation.noise_scale must be finite and >= 0'),
    ({'noise_time_constant': 0.0}, 'adaptation.noise_time_constant must be finite and > 0'),
    ({'plant_gain_estimate': 'median'}, 'adaptation.plant_gain_estimate must be one of'),
    ({'identification': 'gain', 'plant_gain_estimate': 'instrument'},
     "plant_gain_estimate 'instrument' needs feedforward_correction"),
    ({'plant_gain_time_constant': 0.0},
     'adaptation.plant_gain_time_constant must be finite and > 0'),
    ({'lead_step': 'mit'}, 'adaptation.lead_step must be one of'),
    ({'lead_time_constant': -1.0}, 'adaptation.lead_time_constant must be finite and > 0'),
    ({'bandwidth_floor': 1}, 'adaptation.bandwidth_floor must be true or false, got 1'),
])
def test_bad_settings_name_the_field(settings, message):
    with pytest.raises(AdapterError, match=message):
        AdaptationSettings(**settings)


def lead_adapter(**adaptation):
    encoding = Encoding(adaptation=AdaptationSettings(identification='gain', **adaptation))
    params = encoding.decode(encoding.random(np.random.default_rng(0), 1)[0])
    return GainAdapter(replace(params, kp=np.full(3, 2.0), ki=np.full(3, 1.0), kd=np.zeros(3),
                               eta_gains=np.zeros(3)))


def test_the_lead_follows_the_error_through_its_sensitivity_filter():
    a = lead_adapter(lead_rate=100.0, initial_lead=0.01)
    np.testing.assert_allclose(a.lead, 0.01)
    pose, command = np.zeros(3), np.array([0.1, 0.0, 0.0])
    acceleration = np.array([1.0, 0.0, 0.0])
    reference = np.array([0.002, 0.0, 0.0])  # eps = s_r - y = 2 mm on x
    a.step(pose, command, reference, 0.02, reference_acceleration=acceleration)  # first: no step
    np.testing.assert_allclose(a.lead, 0.01)
    a.step(pose, command, reference, 0.02, reference_acceleration=acceleration)
    # z = 0.02 (1 - 2 * 0 - 1 * 0) = 0.02, w = 4e-4; tau = 0.01 + 100 * 0.02 * 0.002 * 0.02
    np.testing.assert_allclose(a.lead_sensitivity, [0.02, 0.0, 0.0], rtol=1e-12)
    np.testing.assert_allclose(a.lead, [0.01008, 0.01, 0.01], rtol=1e-12)
    a.step(pose, command, reference, 0.02, reference_acceleration=acceleration)
    # z = 0.02 + 0.02 (1 - 2 * 0.02 - 1 * 4e-4) = 0.039192; tau += 100 * 0.02 * 0.002 * z
    np.testing.assert_allclose(a.lead_sensitivity[0], 0.039192, rtol=1e-12)
    np.testing.assert_allclose(a.lead[0], 0.01008 + 4e-3 * 0.039192, rtol=1e-12)


def test_the_normalised_lead_step_divides_by_the_regressor_power():
    a = lead_adapter(lead_step='normalised', lead_rate=1.0, initial_lead=0.01,
                     lead_time_constant=0.04, dead_zone=0.005)
    pose, command = np.zeros(3), np.array([0.1, 0.0, 0.0])
    acceleration = np.array([1.0, 0.0, 0.0])
    reference = np.array([0.002, 0.0, 0.0])  # eps 2 mm on x, inside the gains' dead zone
    a.step(pose, command, reference, 0.02, reference_acceleration=acceleration)
    a.step(pose, command, reference, 0.02, reference_acceleration=acceleration)
    # z = (0.02, 0, 0); <|z|^2> = 0 + 0.5 (4e-4 - 0) = 2e-4 (blend dt / T = 0.5);
    # dtau = 1 * 0.02 * (0.002 * 0.02) / (2e-4 + 1e-6), the same for the three axes
    np.testing.assert_allclose(a.lead_excitation, 2e-4, rtol=1e-12)
    np.testing.assert_allclose(a.lead, 0.01 + 0.02 * 4e-5 / 2.01e-4, rtol=1e-12)
    assert a.lead.shape == (3,)


def test_the_normalised_lead_identifies_a_motor_lag():
    # The shipped artifact's leader, noise off, on the circle with a 0.1 s lag: the lead
    # starts at half a period and settles at the lag.
    shipped = load_artifact(default_artifact())[0]
    parameters = replace(shipped, adaptation=replace(
        shipped.adaptation, lead_step='normalised', lead_rate=1.0, initial_lead=0.01))
    leads = []
    case = FormationCase(duration_s=20.0, **SCENARIOS['circle'], **PLANTS['lag_0.1s'])
    simulate_formation(case, 1, 0, adapter_parameters=parameters,
                       observe=lambda t, adapter: leads.append(adapter.lead[0, 0, 0]))
    assert abs(leads[-1] - 0.1) < 0.01
    assert np.all(np.abs(np.asarray(leads[-100:]) - leads[-1]) < 2e-3)  # settled


def test_the_lead_stays_within_its_bounds_and_without_acceleration():
    a = lead_adapter(lead_rate=1e6, initial_lead=0.05, lead_bounds=(0.0, 0.1))
    pose, command = np.zeros(3), np.zeros(3)
    for _ in range(3):
        a.step(pose, command, np.array([0.01, -0.01, 0.0]), 0.02,
               reference_acceleration=np.array([1.0, 1.0, 0.0]))
    np.testing.assert_allclose(a.lead, [0.1, 0.0, 0.05])
    a.step(pose, command, np.array([0.01, -0.01, 0.0]), 0.02)  # no acceleration: no step
    np.testing.assert_allclose(a.lead, [0.1, 0.0, 0.05])
    a.reset()
    np.testing.assert_allclose(a.lead, 0.05)


def test_the_controller_adds_the_lead_on_the_reference_acceleration():
    controller = PidTrackingController((1.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    controller.set_lead((0.1, 0.1, 0.0))
    controller.set_plant_gain((0.5, 1.0, 1.0))
    out = controller.step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.2, 0.0, 0.0), 0.02,
                          reference_acceleration=(0.5, -1.0, 3.0))
    # u = (s_r_dot + tau s_r_ddot) / g_hat = ((0.2 + 0.05) / 0.5, -0.1, 0)
    np.testing.assert_allclose(out.velocity, (0.5, -0.1, 0.0), rtol=1e-12)
    with pytest.raises(GainError, match=r'lead must be in \[0, 1\] s'):
        controller.set_lead((-0.01, 0.0, 0.0))
    np.testing.assert_allclose(controller.lead, (0.1, 0.1, 0.0))


def test_reference_acceleration_is_a_difference_of_reference_velocities():
    np.testing.assert_allclose(reference_acceleration(None, (1.0, 2.0, 3.0), 0.02), 0.0)
    np.testing.assert_allclose(reference_acceleration((1.0, 2.0, 3.0), (1.1, 1.9, 3.0), 0.02),
                               (5.0, -5.0, 0.0), rtol=1e-9)


def test_acceleration_between_stamped_references():
    first, second = ((1.0, 2.0, 0.0), 10.0), ((1.1, 1.9, 0.0), 10.02)
    np.testing.assert_allclose(acceleration_between_references(None, first, 0.5), 0.0)
    np.testing.assert_allclose(acceleration_between_references(first, second, 0.5),
                               (5.0, -5.0, 0.0), rtol=1e-9)
    np.testing.assert_allclose(acceleration_between_references(second, first, 0.5), 0.0)
    np.testing.assert_allclose(acceleration_between_references(first, ((2.0, 2.0, 0.0), 11.0),
                                                               0.5), 0.0)  # a 1 s gap


def test_lead_genes_are_an_opt_in_of_the_robust_layout():
    plain = Encoding(robust_genes=True)
    lead = Encoding(robust_genes=True, lead_genes=True)
    assert lead.size == plain.size + 2
    params = lead.decode(np.concatenate([lead.gene_bounds()[1][:-2], [2.0, 0.04]]))
    assert params.adaptation.lead_rate == pytest.approx(100.0)
    assert params.adaptation.initial_lead == pytest.approx(0.04)
    assert not plain.decode(plain.gene_bounds()[0]).adaptation.uses_lead
    with pytest.raises(ValueError, match='lead_genes needs robust_genes'):
        Encoding(lead_genes=True)


def schedule_adapter(adapt=True, **adaptation):
    encoding = Encoding(adaptation=AdaptationSettings(identification='gain', **adaptation))
    params = encoding.decode(encoding.random(np.random.default_rng(0), 1)[0])
    return GainAdapter(replace(params, kp=np.full(3, 8.0), ki=np.full(3, 4.0),
                               kd=np.full(3, 0.1), eta_gains=np.zeros(3)), adapt=adapt)


def test_the_noise_schedule_on_hand_computed_corrections():
    """Three steps at dt 0.1 with the command (1, 0, 0) and plant gain 1: the corrections
    c = y(k) - y(k-1) - dt u are (0, 0), then (0.002, -0.004); n = 0.5 * (0.002^2 + 0.004^2) / 2
    = 5e-6 after one blend of dt / T_n = 0.1 / 0.5 = 0.2: n = 1e-6; rho = 1 / (1 + 1e-6 /
    0.001^2) = 0.5, so K_P 8 -> 4, K_I 4 -> 1, K_D 0.1 -> 0.05."""
    a = schedule_adapter(noise_scale=0.001, noise_time_constant=0.5)
    command = np.array([1.0, 0.0, 0.0])
    poses = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.202, -0.004, 0.0]])
    for pose in poses[:2]:
        a.step(pose, command, pose, 0.1)  # on the reference: tracking
    assert a.noise_variance == 0.0 and a.bandwidth_factor == 1.0
    gains = a.step(poses[2], command, poses[2], 0.1)
    np.testing.assert_allclose(a.noise_variance, 1e-6, rtol=1e-9)
    np.testing.assert_allclose(a.bandwidth_factor, 0.5, rtol=1e-9)
    np.testing.assert_allclose(gains, [[4.0] * 3, [1.0] * 3, [0.05] * 3], rtol=1e-9)
    np.testing.assert_allclose(a.kp, 4.0, rtol=1e-9)
    np.testing.assert_allclose(a.gains[0], 8.0)  # the adapted gains themselves are unscaled


def test_a_steady_model_error_is_not_noise():
    """A plant 20 % slower than its model: a constant correction every step, no noise."""
    a = schedule_adapter(noise_scale=0.001)
    command = np.array([0.5, -0.3, 0.0])
    for k in range(50):
        pose = 0.8 * k * 0.02 * command
        a.step(pose, command, pose, 0.02)
    assert a.noise_variance < 1e-20 and a.kp == pytest.approx(8.0)


def test_white_measurement_noise_lowers_the_bandwidth():
    """White pose noise of sigma 4 mm: c(k) = w(k) - w(k-1), its difference has variance
    6 sigma^2 per axis, so n -> 3 sigma^2 = 4.8e-5 m^2 and at sigma_n = sqrt(3) 4 mm rho -> 1/2."""
    noise = np.random.default_rng(5).normal(0.0, 0.004, (1500, 3))
    a = schedule_adapter(noise_scale=np.sqrt(3.0) * 0.004)
    command = np.array([0.5, 0.0, 0.0])
    for k in range(len(noise)):
        a.step(k * 0.02 * command + noise[k], command, k * 0.02 * command, 0.02)
    assert 0.8 * 4.8e-5 < float(a.noise_variance) < 1.2 * 4.8e-5
    assert 0.45 < float(a.bandwidth_factor) < 0.55


def test_the_bandwidth_floor_is_sqrt_m_over_n_per_k_p():
    a = schedule_adapter(noise_scale=0.001, bandwidth_floor=True)
    a.noise_variance = np.array(1e-6)  # rho = 1 / (1 + 1) = 0.5
    for m, expected in ((4e-6, 0.5),        # K* = sqrt(4) = 2 /s, 2 / 8 = 0.25 < rho
                        (2.56e-5, 0.6325),  # K* = sqrt(25.6) = 5.06 /s, / 8 = 0.6325
                        (1e-4, 1.0)):       # K* = 10 /s above k_P: at most the gains
        a.reference_noise = np.array(m)
        np.testing.assert_allclose(a.bandwidth_factor, expected, rtol=1e-4)
    a.noise_variance = np.array(0.0)  # no noise: no schedule, whatever m
    np.testing.assert_allclose(a.bandwidth_factor, 1.0)


def test_the_reference_noise_is_the_white_part_of_the_reference_velocity():
    """White noise of sigma 5 mm/s on a circle's velocity gives m -> sigma^2 (the second
    difference has variance 6 sigma^2 per axis); the circle alone gives ~0."""
    time = np.arange(1500) * 0.02
    circle = 0.35 * np.stack([-np.sin(0.35 * time), np.cos(0.35 * time), 0.0 * time], axis=-1)
    noise = np.random.default_rng(7).normal(0.0, 0.005, circle.shape)
    for velocity, low, high in ((circle, 0.0, 1e-9), (circle + noise, 0.8 * 2.5e-5,
                                                       1.2 * 2.5e-5)):
        a = schedule_adapter(noise_scale=0.001, bandwidth_floor=True)
        for k, z in enumerate(velocity):
            a.step(np.zeros(3), np.zeros(3), np.zeros(3), 0.02, reference_velocity=z)
        assert low <= float(a.reference_noise) <= high


def test_the_schedule_leaves_fixed_gains_alone_and_is_off_at_zero():
    noise = np.random.default_rng(6).normal(0.0, 0.004, (100, 3))
    for a in (schedule_adapter(adapt=False, noise_scale=0.004), schedule_adapter()):
        for k in range(len(noise)):
            a.step(noise[k], np.zeros(3), np.zeros(3), 0.02)
        assert a.bandwidth_factor == 1.0
        np.testing.assert_allclose(a.applied_gains, a.gains)


def test_the_gain_step_carries_the_schedule_by_the_chain_rule():
    a = adapter()
    a.noise_variance = np.array(1e-6)
    a.parameters = replace(a.parameters, adaptation=replace(a.parameters.adaptation,
                                                            noise_scale=0.001))
    a._gain_step(np.full(3, 0.01), np.full(3, 0.8), np.full(3, 0.02), dt=0.02)
    # The paper's term 10 * 0.01 * 0.8 * 0.02 = 0.0016 on K_P, times rho = 0.5.
    np.testing.assert_allclose(a.gains[0], 3.0008, rtol=1e-12)
    np.testing.assert_allclose(a.kp, 1.5004, rtol=1e-12)


def test_noise_genes_are_an_opt_in_of_the_robust_layout():
    plain = Encoding(robust_genes=True)
    scheduled = Encoding(robust_genes=True, noise_genes=True)
    assert scheduled.size == plain.size + 1
    params = scheduled.decode(np.concatenate([scheduled.gene_bounds()[1][:-1], [-2.5]]))
    assert params.adaptation.noise_scale == pytest.approx(10 ** -2.5)
    assert not plain.decode(plain.gene_bounds()[0]).adaptation.schedules_gains
    with pytest.raises(ValueError, match='noise_genes needs robust_genes'):
        Encoding(noise_genes=True)


def test_a_gap_between_samples_is_not_noise():
    """A tuner that skipped two seconds (a hold): the step across the gap and the next one
    make no sample, so a jump of 5 cm leaves n where it was."""
    a = schedule_adapter(noise_scale=0.001)
    command = np.array([0.5, 0.0, 0.0])
    for k in range(10):
        a.step(k * 0.02 * command, command, k * 0.02 * command, 0.02)
    for pose, dt in (([0.14, 0.05, 0.0], 0.25), ([0.15, 0.05, 0.0], 0.02)):  # 0.25: clipped
        a.step(np.array(pose), command, np.array(pose), dt)
    assert a.noise_variance < 1e-20
    a.step(np.array([0.16, 0.05, 0.0]), command, np.array([0.16, 0.05, 0.0]), 0.02)
    assert a.noise_variance < 1e-20 and a.bandwidth_factor == pytest.approx(1.0)


def instrument_adapter(**adaptation):
    return schedule_adapter(feedforward_correction=True, plant_gain_estimate='instrument',
                            **adaptation)


def test_the_instrumental_plant_gain_on_hand_computed_moments():
    """dt 0.1, averaging 0.5 s (blend 0.2): the robot moves 0.08 m per step on a command and
    a reference of 1 m/s in x. The third step makes the first sample (the second has no
    previous period to compare with): <z . v> = 0.2 * 0.8, <z . u> = 0.2 * 1, g = 0.8, for
    the three axes."""
    a = instrument_adapter(plant_gain_time_constant=0.5)
    command = reference = np.array([1.0, 0.0, 0.0])
    for k in range(2):
        a.step(np.array([0.08 * k, 0.0, 0.0]), command, np.zeros(3), 0.1,
               reference_velocity=reference)
    np.testing.assert_allclose(a.plant_gain, 1.0)
    a.step(np.array([0.16, 0.0, 0.0]), command, np.zeros(3), 0.1, reference_velocity=reference)
    np.testing.assert_allclose(a.instrument_moments, [0.16, 0.2], rtol=1e-12)
    np.testing.assert_allclose(a.plant_gain, [0.8, 0.8, 0.8], rtol=1e-12)


def test_the_instrument_is_not_biased_by_noise_fed_back_through_the_command():
    """A plant of gain 0.8 under a high-gain loop on a noisy estimate (sigma 1 cm): the
    command carries -K times the noise, which the differenced estimate carries too, so a
    regression of v on u is biased up; the reference is not."""
    rng = np.random.default_rng(9)
    a = instrument_adapter(plant_gain_time_constant=20.0)
    dt, gain, kp, z = 0.02, 0.8, 20.0, np.array([0.5, 0.0, 0.0])
    truth, estimate, command = np.zeros(3), np.zeros(3), np.zeros(3)
    us, vs = [], []
    for k in range(5000):
        reference = z * k * dt
        command = z / a.plant_gain + kp * (reference - estimate) / a.plant_gain
        truth = truth + dt * gain * command
        previous, estimate = estimate, truth + rng.normal(0.0, 0.01, 3)
        a.step(estimate, command, reference + z * dt, dt, reference_velocity=z)
        us.append(command[0])
        vs.append((estimate[0] - previous[0]) / dt)
    us, vs = np.array(us[1000:]), np.array(vs[1000:])
    assert abs(a.plant_gain[0] - gain) < 0.05
    assert np.sum(us * vs) / np.sum(us * us) > gain + 0.1


def test_a_reference_at_rest_identifies_nothing():
    a = instrument_adapter()
    for k in range(100):
        a.step(np.array([0.01 * k, 0.0, 0.0]), np.array([0.5, 0.0, 0.0]), np.zeros(3), 0.02,
               reference_velocity=np.zeros(3))
    np.testing.assert_allclose(a.plant_gain, 1.0)


@pytest.mark.parametrize('reference, saturated', [
    (np.array([0.1, 0.0, 0.0]), False),  # 10 cm off the reference: recovering, not tracking
    (np.zeros(3), True),                 # the wheel limit scaled the command
])
def test_a_transient_is_not_noise(reference, saturated):
    """A 1 cm jump of the correction while recovering: neither that step nor the next one
    makes a sample; two tracking steps later the schedule measures again."""
    a = schedule_adapter(noise_scale=0.001)
    command = np.array([0.5, 0.0, 0.0])
    poses = [k * 0.02 * command for k in range(5)]
    for pose in poses:
        a.step(pose, command, pose, 0.02)
    jumped = poses[-1] + 0.02 * command + np.array([0.0, 0.01, 0.0])
    a.step(jumped, command, jumped + reference, 0.02, saturated=saturated)
    a.step(jumped + 0.02 * command, command, jumped + 0.02 * command, 0.02)
    assert a.noise_variance < 1e-20
    a.step(jumped + 0.04 * command, command, jumped + 0.04 * command, 0.02)
    assert a.noise_variance < 1e-20  # a steady step after the jump: its difference is 0
