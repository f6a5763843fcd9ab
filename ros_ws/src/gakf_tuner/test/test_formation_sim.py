import numpy as np
import pytest

from gakf_tuner.formation_sim import FormationCase, broadcast_parameters, simulate_formation
from gakf_tuner.training import Encoding

GAINS = ((4.0, 4.0, 4.0), (0.5, 0.5, 0.5), (0.05, 0.05, 0.05))


def test_noise_free_replications_are_identical_and_converge():
    result = simulate_formation(FormationCase(duration_s=15.0), 3, seed=0, gains=GAINS)
    assert np.all(result['leader_rms_m'] == result['leader_rms_m'][0])
    assert result['leader_settling_s'][0] < 4.0
    assert result['leader_rms_m'][0] < 0.005 and result['follower_rms_m'][0] < 0.01


def test_noisy_replications_differ_and_are_reproducible():
    case = FormationCase(duration_s=12.0, sensor_sigma_xy=0.01, sensor_sigma_theta=0.01,
                         wheel_speed_noise_std=0.2)
    a = simulate_formation(case, 4, seed=3, gains=GAINS)
    b = simulate_formation(case, 4, seed=3, gains=GAINS)
    np.testing.assert_array_equal(a['leader_rms_m'], b['leader_rms_m'])
    assert len(set(np.round(a['leader_rms_m'], 9))) == 4


def test_adapter_parameters_broadcast_to_every_robot():
    params = Encoding().decode(Encoding().random(np.random.default_rng(0), 1)[0])
    batched = broadcast_parameters(params, (2, 3))
    assert batched.centres.shape == (2, 3) + params.centres.shape
    np.testing.assert_array_equal(batched.kp[1, 2], params.kp)
    result = simulate_formation(FormationCase(duration_s=12.0), 2, seed=0,
                                adapter_parameters=params)
    assert result['resets'] == 0 and np.all(np.isfinite(result['leader_rms_m']))


def test_formation_sim_matches_the_single_robot_simulator_for_the_leader():
    from omni_robot.metrics import error_summary, position_error
    from omni_robot.robot_core import RobotConfig, RobotCore
    from omni_robot.simulation import simulate_tracking
    from formation_broadcast.trajectories import Circle
    result = simulate_formation(FormationCase(duration_s=15.0), 1, seed=0, gains=GAINS)
    core = RobotCore(RobotConfig(), (1.25, -0.5, 0.0), np.random.default_rng(0))
    log = simulate_tracking(core, Circle().sample, 15.0, 0.02)
    summary = error_summary(log.time[1:], position_error(log.true_pose, log.reference_pose)[1:])
    assert result['leader_rms_m'][0] == pytest.approx(summary['rms_m'], rel=1e-9)


def test_observe_sees_every_adapter_step_with_its_time():
    params = Encoding().decode(Encoding().random(np.random.default_rng(0), 1)[0])
    times, batches = [], []
    simulate_formation(FormationCase(duration_s=1.0), 2, seed=0, adapter_parameters=params,
                       steady_from_s=0.5, observe=lambda t, adapter: (times.append(t),
                                                   batches.append(adapter.batch_shape)))
    np.testing.assert_allclose(times, 0.02 * np.arange(1, 51))
    assert set(batches) == {(2, 3)}
