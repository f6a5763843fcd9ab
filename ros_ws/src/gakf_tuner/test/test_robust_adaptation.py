"""The robust law's options, each on a hand-computed case (docs/ALGORITHMS.md, "Robust adaptation")."""

from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner.adapter import AdaptationSettings, AdapterError, GainAdapter, dead_zone
from gakf_tuner.rbf import RBFNetwork, TrainingSettings
from gakf_tuner.training import Encoding
from omni_robot.controller import GainError, PidTrackingController, reference_acceleration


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
