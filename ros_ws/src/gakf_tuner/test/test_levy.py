import numpy as np
import pytest

from gakf_tuner.levy import LevyError, levy_steps, mantegna_sigma


def test_sigma_for_the_default_beta():
    assert mantegna_sigma(1.5) == pytest.approx(0.6966, abs=1e-4)


def test_sigma_matches_the_formula_at_another_beta():
    from math import gamma, pi, sin
    beta = 1.2
    expected = (gamma(2.2) * sin(pi * 0.6) / (gamma(1.1) * 1.2 * 2 ** 0.1)) ** (1 / 1.2)
    assert mantegna_sigma(beta) == pytest.approx(expected)


def test_steps_have_a_heavy_tail():
    steps = levy_steps(np.random.default_rng(0), 1.5, 200_000)
    gaussian = np.random.default_rng(0).normal(0.0, np.std(steps[np.abs(steps) < 5]), 200_000)
    # P(|s| > 10) of a Levy(1.5) step is about 1.2 % (power-law tail ~ s^-1.5); a Gaussian
    # with the same core spread (std ~1.25) essentially never gets there.
    assert np.mean(np.abs(steps) > 10.0) > 0.008
    assert np.mean(np.abs(gaussian) > 10.0) == 0.0
    assert np.mean(np.abs(steps) > 100.0) > 0.0003
    assert np.median(np.abs(steps)) == pytest.approx(0.63, abs=0.03)


def test_reproducible_and_validated():
    a = levy_steps(np.random.default_rng(4), 1.5, 10)
    b = levy_steps(np.random.default_rng(4), 1.5, 10)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(LevyError, match=r'beta must be in \(0, 2\), got 3.0'):
        mantegna_sigma(3.0)
    with pytest.raises(LevyError, match=r'beta must be in \(0, 2\), got 2.0'):
        mantegna_sigma(2.0)
