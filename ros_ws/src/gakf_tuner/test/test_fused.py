"""The compiled closed loop equals the node cores run one individual at a time."""

from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner import fused
from gakf_tuner.rbf import TrainingSettings
from gakf_tuner.training import (Encoding, TrainingScenario, evaluate_individually,
                                 evaluate_population, reference, simulate, take)

pytestmark = pytest.mark.skipif(not fused.available(), reason='numba is not installed')

SHORT = replace(TrainingScenario(), duration_s=4.0)
CONFIG = SHORT.robot_config((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def compiled(parameters, scenario=SHORT, adapt=True):
    return fused.fitness(parameters.validate(), scenario, CONFIG, *reference(scenario),
                         adapt=adapt)


def test_random_chromosomes_score_as_on_the_node_cores():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(11), 6)
    rmse, resets = compiled(encoding.decode(genes))
    np.testing.assert_allclose(rmse, evaluate_individually(genes, encoding, SHORT), rtol=1e-12)
    np.testing.assert_array_equal(resets, 0)
    assert len(set(np.round(rmse, 6))) == 6
    np.testing.assert_array_equal(evaluate_population(genes, encoding, SHORT), rmse)


def test_saturating_wheels_and_the_held_integral_match():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(5), 3)
    parameters = replace(encoding.decode(genes), kp=np.full((3, 3), 20.0),
                         ki=np.full((3, 3), 5.0))
    far = replace(SHORT, start_pose=(3.0, -2.0, 2.5))  # 20 x 3 m asks for far over 30 rad/s
    expected = [simulate(take(parameters, i), far) for i in range(3)]
    np.testing.assert_allclose(compiled(parameters, far)[0], expected, rtol=1e-12)


@pytest.mark.filterwarnings('ignore:overflow:RuntimeWarning')
def test_divergence_resets_are_counted_and_replayed_alike():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(7), 3)
    parameters = replace(encoding.decode(genes), max_abs_weight=1.6)  # weights start in +-1.5
    rmse, resets = compiled(parameters)
    for i in range(3):
        alone, _, _, alone_resets = simulate(take(parameters, i), SHORT, record=True)
        assert rmse[i] == pytest.approx(alone, rel=1e-12)
        assert resets[i] == alone_resets
    assert resets.sum() > 0


def test_gradient_weights_and_fixed_gains_match():
    encoding = Encoding(training=TrainingSettings(weight_training='gradient'))
    genes = encoding.random(np.random.default_rng(8), 3)
    parameters = encoding.decode(genes)
    for adapt in (True, False):
        expected = [simulate(take(parameters, i), SHORT, adapt=adapt) for i in range(3)]
        np.testing.assert_allclose(compiled(parameters, adapt=adapt)[0], expected, rtol=1e-12)


def test_noisy_scenarios_are_left_to_the_numpy_path():
    noisy = replace(SHORT, sensor_sigma_xy=0.01, seed=4)
    assert not fused.supports(noisy, CONFIG) and fused.supports(SHORT, CONFIG)
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(12), 2)
    with pytest.raises(ValueError, match='needs numba and a noise-free scenario'):
        compiled(encoding.decode(genes), noisy)
    np.testing.assert_array_equal(evaluate_population(genes, encoding, noisy),
                                  simulate(encoding.decode(genes), noisy))
