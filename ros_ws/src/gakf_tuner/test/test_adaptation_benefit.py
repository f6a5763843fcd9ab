"""On a mismatched plant, online adaptation lowers the tracking error versus fixed gains."""

import os
from dataclasses import replace

import numpy as np
import pytest

from gakf_tuner.artifact import load_artifact
from gakf_tuner.training import TrainingScenario, simulate

SHIPPED = os.path.join(os.path.dirname(__file__), '..', 'config', 'circle_artifact.yaml')
#: Wheel radius 20 % smaller than the controller believes, 0.05 s motor lag; 30 s of circle.
MISMATCHED = replace(TrainingScenario(), duration_s=30.0)


def steady_rms(parameters, scenario, adapt):
    _, errors, gains, resets = simulate(parameters, scenario, adapt=adapt, record=True)
    assert resets == 0
    return float(np.sqrt(np.mean(errors[500:] ** 2))), gains


@pytest.fixture(scope='module')
def artifact():
    return load_artifact(SHIPPED)[0]


def test_shipped_artifact_adapting_beats_it_fixed(artifact):
    adaptive, gains = steady_rms(artifact, MISMATCHED, adapt=True)
    fixed, _ = steady_rms(artifact, MISMATCHED, adapt=False)
    # The identified plant gain corrects the command; without noise the schedule leaves the
    # gains whole (rho = 1). The gain step raises K_P on x and y while the start's error is
    # large and the leakage pulls it back as the error vanishes (measured: 4.4 -> its bound
    # 20 within half a second, 15 at 5 s, 7.1 at 20 s, 5.5 at 30 s; 0.31 mm vs 17.7 mm RMS).
    assert adaptive < 0.2 * fixed
    kp = np.array([g[0][:2] for g in gains])
    assert np.all(kp[:50].max(axis=0) > 2.0 * artifact.kp[:2])  # the first second
    assert np.all((artifact.kp[:2] < kp[-1]) & (kp[-1] < 0.5 * kp[:50].max(axis=0)))


def test_adaptation_rescues_the_default_gains(artifact):
    default = replace(artifact, kp=np.full(3, 4.0), ki=np.full(3, 0.5), kd=np.full(3, 0.05))
    adaptive, _ = steady_rms(default, MISMATCHED, adapt=True)
    fixed, _ = steady_rms(default, MISMATCHED, adapt=False)
    assert adaptive < 0.1 * fixed  # measured: 0.86 mm vs 43 mm
    assert fixed > 0.035


def test_held_out_daisy_also_improves(artifact):
    daisy = replace(MISMATCHED, trajectory={'type': 'daisy'}, start_pose=(0.7, -0.4, 0.0))
    adaptive, _ = steady_rms(artifact, daisy, adapt=True)
    fixed, _ = steady_rms(artifact, daisy, adapt=False)
    assert adaptive < 0.3 * fixed  # measured: 1.9 vs 12.6 mm
