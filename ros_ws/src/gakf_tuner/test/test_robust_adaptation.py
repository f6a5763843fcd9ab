"""The robust law's options, each on a hand-computed case (docs/ALGORITHMS.md, "Robust adaptation")."""

from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner.adapter import AdaptationSettings, AdapterError, GainAdapter, dead_zone
from gakf_tuner.rbf import RBFNetwork, TrainingSettings
from gakf_tuner.training import Encoding
from omni_robot.controller import GainError, PidTrackingController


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
])
def test_bad_settings_name_the_field(settings, message):
    with pytest.raises(AdapterError, match=message):
        AdaptationSettings(**settings)
