import numpy as np
import pytest

from gakf_tuner.rbf import (NetworkError, RBFNetwork, TrainingSettings, check_parameters,
                            hidden_layer, input_jacobian, output)


def test_hand_computed_forward_pass():
    centres = np.array([[0.0, 0.0], [1.0, 1.0]])
    widths = np.array([1.0, 2.0])
    weights = np.array([2.0, -1.0])
    x = np.array([1.0, 0.0])
    h = hidden_layer(x, centres, widths)
    # ||x - C1||^2 = 1 -> exp(-1/2); ||x - C2||^2 = 1 -> exp(-1/8)
    np.testing.assert_allclose(h, [np.exp(-0.5), np.exp(-0.125)])
    y, _ = output(x, centres, widths, weights)
    assert y == pytest.approx(2 * np.exp(-0.5) - np.exp(-0.125))


def test_input_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    centres, widths, weights = rng.normal(size=(6, 3)), rng.uniform(0.5, 2, 6), rng.normal(size=6)
    x = rng.normal(size=3)
    numeric = [(output(x + d, centres, widths, weights)[0]
                - output(x - d, centres, widths, weights)[0]) / 2e-6 for d in 1e-6 * np.eye(3)]
    np.testing.assert_allclose(input_jacobian(x, centres, widths, weights), numeric, atol=1e-8)


def test_gradient_step_lowers_the_error_on_its_sample():
    rng = np.random.default_rng(5)
    for training in ('kf', 'gradient'):
        net = RBFNetwork(rng.normal(size=(5, 3)), np.ones(5), rng.normal(size=5),
                         TrainingSettings(weight_training=training, momentum=0.0))
        x, target = np.array([0.2, -0.1, 0.4]), 1.5
        before = net.train(x, target)
        after = target - net.predict(x)
        assert abs(after) < abs(before)


def identification_rms(training, steps=2000):
    """RMS prior error per 400-step window identifying v = 0.8 u + 0.1 v_prev."""
    rng = np.random.default_rng(0)
    net = RBFNetwork(rng.uniform(-1.5, 1.5, (5, 3)), np.ones(5), np.zeros(5),
                     TrainingSettings(weight_training=training))
    inputs = np.random.default_rng(1).uniform(-0.8, 0.8, steps)
    v_prev = u_prev = 0.0
    errors = []
    for u in inputs:
        v = 0.8 * u + 0.1 * v_prev
        errors.append(net.train(np.array([u, v_prev, u_prev]), v))
        v_prev, u_prev = v, u
    return np.sqrt(np.mean(np.reshape(errors, (-1, 400)) ** 2, axis=1))


def test_kf_weights_identify_a_known_plant_faster_than_gradient():
    kf, gradient = identification_rms('kf'), identification_rms('gradient')
    assert kf[0] < 0.6 * gradient[0]       # first 400 steps: 0.15 vs 0.33
    assert np.all(kf <= gradient)
    assert kf[-1] < 0.07


def test_weight_covariance_stays_symmetric_psd():
    rng = np.random.default_rng(2)
    net = RBFNetwork(rng.normal(size=(4, 6, 3)), np.ones((4, 6)), np.zeros((4, 6)))
    for _ in range(300):
        net.train(rng.normal(size=(4, 3)), rng.normal(size=4))
    cov = net.weight_covariance
    np.testing.assert_array_equal(cov, np.swapaxes(cov, -1, -2))
    assert np.all(np.linalg.eigvalsh(cov) > 0)


def test_batched_network_equals_individual_networks():
    rng = np.random.default_rng(8)
    c, b, w = rng.normal(size=(3, 5, 3)), rng.uniform(0.5, 2, (3, 5)), rng.normal(size=(3, 5))
    batch = RBFNetwork(c, b, w)
    singles = [RBFNetwork(c[i], b[i], w[i]) for i in range(3)]
    for _ in range(20):
        x, target = rng.normal(size=(3, 3)), rng.normal(size=3)
        batch.train(x, target)
        for i, single in enumerate(singles):
            single.train(x[i], target[i])
    for i, single in enumerate(singles):
        np.testing.assert_allclose(batch.weights[i], single.weights, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batch.centres[i], single.centres, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize('args, message', [
    ((np.zeros(3), np.ones(3), np.ones(3)), r'centres must have shape \(\.\.\., m, n\)'),
    ((np.zeros((3, 2)), np.ones(2), np.ones(3)), r'widths must have shape \(3,\), got \(2,\)'),
    ((np.zeros((3, 2)), np.ones(3), np.ones(4)), r'weights must have shape \(3,\)'),
    ((np.zeros((3, 2)), np.array([1, 0, 1.0]), np.ones(3)), 'widths must be > 0'),
    ((np.full((3, 2), np.nan), np.ones(3), np.ones(3)), 'centres must be finite'),
])
def test_bad_parameters_are_rejected(args, message):
    with pytest.raises(NetworkError, match=message):
        check_parameters(*args)


def test_bad_settings_are_rejected():
    with pytest.raises(NetworkError, match="weight_training must be one of"):
        TrainingSettings(weight_training='lms')
    with pytest.raises(NetworkError, match='kf_measurement_noise must be finite and > 0'):
        TrainingSettings(kf_measurement_noise=0.0)
