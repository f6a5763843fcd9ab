import os

import numpy as np
import pytest
import yaml

import gakf_tuner
from gakf_tuner.artifact import ArtifactError, load_artifact, save_artifact
from gakf_tuner.adapter import AdaptationSettings
from gakf_tuner.training import Encoding, take

SHIPPED = os.path.join(os.path.dirname(__file__), '..', 'config', 'circle_artifact.yaml')


@pytest.fixture
def artifact(tmp_path):
    encoding = Encoding()
    params = encoding.decode(encoding.random(np.random.default_rng(0), 1)[0])
    path = tmp_path / 'artifact.yaml'
    save_artifact(str(path), params, {'seed': 0, 'command': 'test'})
    return path, params


def test_round_trip(artifact):
    path, params = artifact
    loaded, provenance = load_artifact(str(path))
    for name in ('centres', 'widths', 'weights', 'kp', 'ki', 'kd', 'eta_gains'):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(params, name))
    assert loaded.training == params.training and loaded.bounds == params.bounds
    assert provenance == {'seed': 0, 'command': 'test'}


def mutate(path, change):
    data = yaml.safe_load(path.read_text())
    change(data)
    path.write_text(yaml.safe_dump(data))


@pytest.mark.parametrize('change, message', [
    (lambda d: d.update(format_version=3), r'format_version: must be one of \[1, 2\], got 3'),
    (lambda d: d['adaptation'].update(momentum=0.1),
     r'adaptation.momentum: unknown option \(known: identification'),
    (lambda d: d['adaptation'].update(dead_zone=-0.001),
     'adaptation.dead_zone: must be >= 0, got -0.001'),
    (lambda d: d['adaptation'].update(leakage=-1.0), 'adaptation.leakage: must be >= 0'),
    (lambda d: d['adaptation'].pop('increment_penalty'), 'adaptation.increment_penalty: missing'),
    (lambda d: d['adaptation'].update(lead_rate=-2.0), 'adaptation.lead_rate: must be >= 0'),
    (lambda d: d['adaptation'].update(lead_bounds=[0.0, 2.0]),
     'adaptation.lead_bounds must satisfy 0 <= lo <= hi <= 1'),
    (lambda d: d['adaptation'].update(noise_scale=-0.004),
     'adaptation.noise_scale: must be >= 0, got -0.004'),
    (lambda d: d['adaptation'].update(noise_time_constant=0.0),
     'adaptation.noise_time_constant must be finite and > 0, got 0.0'),
    (lambda d: d['adaptation'].update(identification='jacobian'),
     'adaptation.identification must be one of'),
    (lambda d: d['adaptation'].update(feedforward_correction='yes'),
     'adaptation.feedforward_correction: must be bool'),
    (lambda d: d['adaptation'].update(lead_step='mit'), 'adaptation.lead_step must be one of'),
    (lambda d: d['adaptation'].update(lead_time_constant=-2.0),
     'adaptation.lead_time_constant: must be >= 0'),
    (lambda d: d['adaptation'].update(bandwidth_floor=3),
     'adaptation.bandwidth_floor: must be bool'),
    (lambda d: d['parameters'].pop('y'), 'parameters.y.centres: missing'),
    (lambda d: d['parameters']['x'].update(widths=[1.0, 1.0]),
     r'parameters.x.widths: must have shape \[5\], got \[2\]'),
    (lambda d: d['parameters']['theta']['weights'].__setitem__(0, float('nan')),
     'parameters.theta.weights: must be finite'),
    (lambda d: d['parameters']['x']['widths'].__setitem__(2, 0.0),
     'parameters.x.widths: must be > 0'),
    (lambda d: d['bounds'].update(kp=[5.0, 1.0]), r'bounds.kp: must be ordered'),
    (lambda d: d['initial_gains'].update(kp=[100.0, 1.0, 1.0]), 'outside bounds.kp'),
    (lambda d: d['learning'].update(weight_training='lms'), 'weight_training must be one of'),
    (lambda d: d['learning'].update(kf_measurement_noise=-1.0),
     'learning.kf_measurement_noise: must be > 0'),
    (lambda d: d['network'].update(hidden_units='five'), 'network.hidden_units: must be int'),
])
def test_each_malformed_field_is_named(artifact, change, message):
    path, _ = artifact
    mutate(path, change)
    with pytest.raises(ArtifactError, match=message) as info:
        load_artifact(str(path))
    assert str(path) in str(info.value)


def test_a_version_1_artifact_loads_as_the_papers_law(artifact):
    path, _ = artifact
    mutate(path, lambda d: (d.update(format_version=1), d.pop('adaptation')))
    loaded, _ = load_artifact(str(path))
    assert loaded.adaptation == AdaptationSettings()


def test_an_artifact_from_before_the_lead_and_the_schedule_loads_without_them(artifact):
    path, _ = artifact
    mutate(path, lambda d: [d['adaptation'].pop(k) for k in (
        'lead_rate', 'initial_lead', 'lead_bounds', 'noise_scale', 'noise_time_constant',
        'lead_step', 'lead_time_constant', 'bandwidth_floor')])
    loaded, _ = load_artifact(str(path))
    assert not loaded.adaptation.uses_lead and loaded.adaptation.lead_bounds == (0.0, 0.3)
    assert not loaded.adaptation.schedules_gains
    assert loaded.adaptation.noise_time_constant == 1.0
    assert loaded.adaptation.lead_step == 'gradient' and not loaded.adaptation.bandwidth_floor


def test_robust_settings_round_trip(tmp_path):
    encoding = Encoding(adaptation=AdaptationSettings(identification='gain',
                                                      feedforward_correction=True),
                        robust_genes=True, lead_genes=True)
    params = take(encoding.decode(encoding.random(np.random.default_rng(1), 2)), 1)
    path = tmp_path / 'robust.yaml'
    save_artifact(str(path), params, {})
    loaded, _ = load_artifact(str(path))
    assert loaded.adaptation == params.adaptation
    assert loaded.adaptation.feedforward_correction and loaded.adaptation.dead_zone >= 0.0
    assert loaded.adaptation.uses_lead
    np.testing.assert_array_equal(loaded.kp[:2], params.kp[:2])


def test_unreadable_and_non_yaml_files(tmp_path):
    with pytest.raises(ArtifactError, match='missing.yaml: cannot read'):
        load_artifact(str(tmp_path / 'missing.yaml'))
    bad = tmp_path / 'bad.yaml'
    bad.write_text('parameters: [unclosed')
    with pytest.raises(ArtifactError, match='bad.yaml: not valid YAML'):
        load_artifact(str(bad))


def test_shipped_artifact_loads_with_its_provenance():
    params, provenance = load_artifact(SHIPPED)
    assert provenance['method'] == 'ga' and provenance['optimizer']['operators'] == 'paper'
    assert provenance['optimizer']['generations'] == 150
    assert provenance['optimizer']['population'] == 40
    # One entry per batch: the initial population and 150 generations.
    assert len(provenance['fitness_history']['batch_best']) == 151
    assert provenance['command'].startswith('ros2 run gakf_tuner optimize')
    assert provenance['package_version'] == gakf_tuner.__version__
    best = provenance['fitness_history']['batch_best']
    assert best[-1] == pytest.approx(provenance['best_fitness_rmse_m'])
    # Scored on fresh noise every generation: the held-out set is scored once at the end.
    assert len(provenance['training']['members']) == 5
    assert 0.0 < provenance['validation_fitness_rmse_m'] < 0.01
    assert provenance['law'] == 'scheduled' and params.adaptation.feedforward_correction
    assert params.adaptation.schedules_gains and provenance['training']['aggregate'] == 'geometric'


def test_versions_agree():
    here = os.path.dirname(__file__)
    xml = open(os.path.join(here, '..', 'package.xml'), encoding='utf-8').read()
    setup = open(os.path.join(here, '..', 'setup.py'), encoding='utf-8').read()
    assert f'<version>{gakf_tuner.__version__}</version>' in xml
    assert f"version='{gakf_tuner.__version__}'" in setup
