"""The compiled closed loop equals the node cores run one individual and one member at a time."""

from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner import fused
from gakf_tuner.adapter import AdaptationSettings
from gakf_tuner.rbf import TrainingSettings
from gakf_tuner.training import (Encoding, ScenarioSet, TrainingScenario, evaluate_individually,
                                 evaluate_population, member_fitness, noisy_set, simulate, take)

pytestmark = pytest.mark.skipif(not fused.available(), reason='numba is not installed')

SHORT = replace(TrainingScenario(), duration_s=4.0)
NOISY_SET = noisy_set(duration_s=4.0, steady_from_s=1.0)
ROBUST = Encoding(adaptation=AdaptationSettings(identification='gain',
                                                feedforward_correction=True),
                  robust_genes=True)


def test_random_chromosomes_score_as_on_the_node_cores():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(11), 6)
    rmse = evaluate_population(genes, encoding, SHORT)
    np.testing.assert_allclose(rmse, evaluate_individually(genes, encoding, SHORT), rtol=1e-12)
    assert len(set(np.round(rmse, 6))) == 6


def kernel_scores(encoding, seed, generation):
    """The compiled member scores of 4 random chromosomes, checked against the numpy batched
    path and the per-individual reference (the node cores); returns ``(genes, noise, scores)``."""
    genes = encoding.random(np.random.default_rng(seed), 4)
    noise = NOISY_SET.draw(generation)
    compiled = member_fitness(genes, encoding, NOISY_SET, noise)
    assert compiled.shape == (4, len(NOISY_SET.members))
    np.testing.assert_allclose(compiled, member_fitness(genes, encoding, NOISY_SET, noise,
                                                        compiled=False), rtol=1e-12)
    np.testing.assert_allclose(NOISY_SET.combine(compiled),
                               evaluate_individually(genes, encoding, NOISY_SET, noise),
                               rtol=1e-12)
    return genes, noise, compiled


def test_the_robust_law_on_the_noisy_set_scores_as_on_the_node_cores():
    kernel_scores(ROBUST, seed=3, generation=7)


def test_the_noise_schedule_scores_as_on_the_node_cores():
    genes, noise, compiled = kernel_scores(replace(ROBUST, noise_genes=True), seed=8,
                                           generation=2)
    unscheduled = member_fitness(genes[:, :-1], ROBUST, NOISY_SET, noise)
    assert np.all(np.abs(compiled - unscheduled) > 1e-9)  # the schedule acts in the kernel


def test_the_instrumental_plant_gain_scores_as_on_the_node_cores():
    instrumental = replace(ROBUST, noise_genes=True, adaptation=replace(
        ROBUST.adaptation, plant_gain_estimate='instrument', plant_gain_time_constant=0.5))
    genes, noise, compiled = kernel_scores(instrumental, seed=12, generation=3)
    network = member_fitness(genes, replace(ROBUST, noise_genes=True), NOISY_SET, noise)
    assert np.all(np.abs(compiled - network) > 1e-9)  # the instrument acts in the kernel


def test_common_random_numbers_and_fresh_draws():
    genes = ROBUST.random(np.random.default_rng(4), 1)
    twice = np.repeat(genes, 2, axis=0)
    same = member_fitness(twice, ROBUST, NOISY_SET, NOISY_SET.draw(1))
    np.testing.assert_array_equal(same[0], same[1])  # one generation: the same draws for all
    other = member_fitness(genes, ROBUST, NOISY_SET, NOISY_SET.draw(2))
    noisy_members = [m.noisy for m in NOISY_SET.members]
    assert np.all(same[0, noisy_members] != other[0, noisy_members])
    np.testing.assert_array_equal(same[0, ~np.array(noisy_members)],
                                  other[0, ~np.array(noisy_members)])


def test_saturating_wheels_and_the_held_integral_match():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(5), 3)
    far = replace(SHORT, start_pose=(3.0, -2.0, 2.5))  # 20 x 3 m asks for far over 30 rad/s
    parameters = replace(encoding.decode(genes), kp=np.full((3, 3), 20.0),
                         ki=np.full((3, 3), 5.0))
    expected = [simulate(take(parameters, i), far) for i in range(3)]
    np.testing.assert_allclose(compiled(parameters, far), expected, rtol=1e-12)


def compiled(parameters, scenario, adapt=True):
    members = ScenarioSet((scenario,), steady_from_s=0.0, transient_weight=1.0)
    from gakf_tuner.training import parameters_fitness
    return parameters_fitness(parameters, members, adapt=adapt)[:, 0]


@pytest.mark.filterwarnings('ignore:overflow:RuntimeWarning')
def test_divergence_resets_are_counted_and_replayed_alike():
    encoding = Encoding()
    genes = encoding.random(np.random.default_rng(7), 3)
    parameters = replace(encoding.decode(genes), max_abs_weight=1.6)  # weights start in +-1.5
    config = SHORT.robot_config()
    from gakf_tuner.training import NoiseTape, reference
    rmse, resets = fused.fitness(parameters.validate(), [SHORT], [config], *reference(SHORT),
                                 [NoiseTape(SHORT.steps(), np.random.default_rng(0))],
                                 np.ones(SHORT.steps()))
    for i in range(3):
        alone, _, _, alone_resets = simulate(take(parameters, i), SHORT, record=True)
        assert rmse[i, 0] == pytest.approx(alone, rel=1e-12)
        assert resets[i, 0] == alone_resets
    assert resets.sum() > 0


def test_gradient_weights_and_fixed_gains_match():
    encoding = Encoding(training=TrainingSettings(weight_training='gradient'))
    genes = encoding.random(np.random.default_rng(8), 3)
    parameters = encoding.decode(genes)
    for adapt in (True, False):
        expected = [simulate(take(parameters, i), SHORT, adapt=adapt) for i in range(3)]
        np.testing.assert_allclose(compiled(parameters, SHORT, adapt=adapt), expected,
                                   rtol=1e-12)


def test_control_on_the_measurement_is_left_to_the_numpy_path():
    config = replace(SHORT.robot_config(), control_on='measurement')
    assert not fused.supports(SHORT, config) and fused.supports(SHORT, SHORT.robot_config())


def test_the_normalised_lead_scores_as_on_the_node_cores():
    normalised = replace(ROBUST, lead_genes=True, adaptation=replace(
        ROBUST.adaptation, lead_step='normalised', lead_time_constant=0.5))
    genes, noise, compiled = kernel_scores(normalised, seed=5, generation=4)
    gradient = member_fitness(genes, replace(ROBUST, lead_genes=True), NOISY_SET, noise)
    assert np.all(np.abs(compiled - gradient) > 1e-9)  # the normalised step acts in the kernel


def test_the_bandwidth_floor_scores_as_on_the_node_cores():
    # A tiny sigma_n puts rho far below the floor the circle's own velocity changes set
    # (sqrt(m / n) / k_P ~ 1e-4), so the floor is what the gains carry.
    floored = replace(ROBUST, adaptation=replace(ROBUST.adaptation, noise_scale=1e-6,
                                                 bandwidth_floor=True))
    genes, noise, compiled = kernel_scores(floored, seed=9, generation=5)
    unfloored = member_fitness(genes, replace(floored, adaptation=replace(
        floored.adaptation, bandwidth_floor=False)), NOISY_SET, noise)
    assert np.all(np.abs(compiled - unfloored) > 1e-9)  # the floor acts in the kernel
