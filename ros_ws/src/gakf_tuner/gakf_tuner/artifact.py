"""The GA's YAML artifact: network shape and parameters, gains, learning settings, bounds, provenance.

Pure core (PyYAML + numpy). :func:`save_artifact` writes a single-individual
:class:`AdapterParameters` with its provenance; :func:`load_artifact`
validates every field and raises :class:`ArtifactError` naming the field and
the file.
"""

import math
import os

import numpy as np
import yaml

from gakf_tuner.adapter import (AXES, GAIN_NAMES, AdaptationSettings, AdapterError,
                                AdapterParameters)
from gakf_tuner.rbf import NetworkError, TrainingSettings

FORMAT_VERSION = 2
#: Version 1 (before the robust law) had no ``adaptation`` block: it loads as the paper's law.
READABLE_VERSIONS = (1, 2)
KIND = 'gakf_tuner/kf-rbfnn-adapter'
NETWORK_INPUTS = ['u(k)', 'v(k-1)', 'u(k-1)']


class ArtifactError(ValueError):
    """A bad artifact file; the message names the file and the field."""


def plain_dict(settings):
    """A settings dataclass as YAML-safe plain data (tuples become lists), for provenance."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(settings).items()}


def _floats(array):
    return np.asarray(array, dtype=float).tolist()


def artifact_dict(parameters, provenance):
    """Plain-data form of one individual's parameters (see module docstring)."""
    t = parameters.training
    return {
        'format_version': FORMAT_VERSION,
        'kind': KIND,
        'network': {'axes': list(AXES), 'hidden_units': int(np.shape(parameters.weights)[-1]),
                    'inputs': NETWORK_INPUTS, 'input_scale_m_s': float(parameters.input_scale)},
        'parameters': {axis: {'centres': _floats(parameters.centres[i]),
                              'widths': _floats(parameters.widths[i]),
                              'weights': _floats(parameters.weights[i])}
                       for i, axis in enumerate(AXES)},
        'initial_gains': {g: _floats(getattr(parameters, g)) for g in GAIN_NAMES},
        'learning': {'eta_gains': _floats(parameters.eta_gains), 'eta_network': t.eta,
                     'momentum': t.momentum, 'weight_training': t.weight_training,
                     'kf_process_noise': t.kf_process_noise,
                     'kf_measurement_noise': t.kf_measurement_noise,
                     'kf_initial_variance': t.kf_initial_variance},
        'bounds': {g: [float(v) for v in parameters.bounds[g]] for g in GAIN_NAMES},
        'max_abs_weight': float(parameters.max_abs_weight),
        'adaptation': parameters.adaptation.as_dict(),
        'provenance': provenance,
    }


def save_artifact(path, parameters, provenance):
    """Write the artifact YAML (creating the folder)."""
    parameters.validate()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(artifact_dict(parameters, provenance), stream, sort_keys=False,
                       default_flow_style=None, width=100)


class _Reader:
    def __init__(self, path, data):
        self.path, self.data = path, data

    def fail(self, field, message):
        raise ArtifactError(f'{self.path}: {field}: {message}')

    def get(self, field, kind=None):
        node = self.data
        for part in field.split('.'):
            if not isinstance(node, dict) or part not in node:
                self.fail(field, 'missing')
            node = node[part]
        if kind is not None and not isinstance(node, kind):
            self.fail(field, f'must be {kind.__name__ if isinstance(kind, type) else kind}')
        return node

    def number(self, field, positive=False, non_negative=False):
        value = self.get(field)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(field, f'must be a finite number, got {value!r}')
        if positive and value <= 0:
            self.fail(field, f'must be > 0, got {value!r}')
        if non_negative and value < 0:
            self.fail(field, f'must be >= 0, got {value!r}')
        return float(value)

    def array(self, field, shape):
        value = self.get(field)
        try:
            array = np.array(value, dtype=float)
        except (TypeError, ValueError):
            self.fail(field, 'must be a (nested) list of numbers')
        if array.shape != shape:
            self.fail(field, f'must have shape {list(shape)}, got {list(array.shape)}')
        if not np.all(np.isfinite(array)):
            self.fail(field, 'must be finite')
        return array


#: Options added after format 2 shipped; absent, they take their defaults (no lead, no
#: noise schedule).
LATER_OPTIONS = ('lead_rate', 'initial_lead', 'lead_bounds', 'noise_scale',
                 'noise_time_constant', 'plant_gain_estimate', 'plant_gain_time_constant',
                 'lead_step', 'lead_time_constant', 'bandwidth_floor')


def _adaptation(reader):
    """The ``adaptation`` block (absent in version 1: the paper's law); unknown options refused."""
    if reader.data.get('format_version') == 1 and 'adaptation' not in reader.data:
        return AdaptationSettings()
    block = reader.get('adaptation', dict)
    known = AdaptationSettings().as_dict()
    for name in block:
        if name not in known:
            reader.fail(f'adaptation.{name}', f'unknown option (known: {", ".join(known)})')
    values = {}
    for name, default in known.items():
        if name not in block and name in LATER_OPTIONS:
            continue  # an artifact from before the option: its default
        if name not in block:
            reader.fail(f'adaptation.{name}', 'missing')
        if isinstance(default, bool):
            values[name] = reader.get(f'adaptation.{name}', bool)
        elif isinstance(default, str):
            values[name] = reader.get(f'adaptation.{name}', str)
        elif isinstance(default, list):
            values[name] = tuple(reader.array(f'adaptation.{name}', (2,)).tolist())
        else:
            values[name] = reader.number(f'adaptation.{name}', non_negative=True)
    return AdaptationSettings(**values)


def load_artifact(path):
    """Load and validate an artifact.

    Returns
    -------
    tuple
        ``(AdapterParameters, provenance dict)``.

    Raises
    ------
    ArtifactError
    """
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except OSError as error:
        raise ArtifactError(f'{path}: cannot read: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise ArtifactError(f'{path}: not valid YAML: {error}') from None
    if not isinstance(data, dict):
        raise ArtifactError(f'{path}: an artifact is a YAML mapping')
    r = _Reader(path, data)
    if r.get('format_version') not in READABLE_VERSIONS:
        r.fail('format_version', f'must be one of {list(READABLE_VERSIONS)}, got '
                                 f'{data.get("format_version")!r}')
    if r.get('network.axes') != list(AXES):
        r.fail('network.axes', f'must be {list(AXES)}')
    hidden = r.get('network.hidden_units', int)
    if hidden < 1:
        r.fail('network.hidden_units', f'must be >= 1, got {hidden}')
    centres = np.stack([r.array(f'parameters.{a}.centres', (hidden, 3)) for a in AXES])
    widths = np.stack([r.array(f'parameters.{a}.widths', (hidden,)) for a in AXES])
    weights = np.stack([r.array(f'parameters.{a}.weights', (hidden,)) for a in AXES])
    for i, axis in enumerate(AXES):
        if not np.all(widths[i] > 0):
            r.fail(f'parameters.{axis}.widths', 'must be > 0')
    gains = {g: r.array(f'initial_gains.{g}', (3,)) for g in GAIN_NAMES}
    bounds = {}
    for g in GAIN_NAMES:
        lo, hi = r.array(f'bounds.{g}', (2,))
        if not 0.0 <= lo <= hi:
            r.fail(f'bounds.{g}', f'must be ordered 0 <= lo <= hi, got {[lo, hi]}')
        bounds[g] = (float(lo), float(hi))
    weight_training = r.get('learning.weight_training', str)
    try:
        training = TrainingSettings(
            eta=r.number('learning.eta_network', non_negative=True),
            momentum=r.number('learning.momentum', non_negative=True),
            weight_training=weight_training,
            kf_process_noise=r.number('learning.kf_process_noise', non_negative=True),
            kf_measurement_noise=r.number('learning.kf_measurement_noise', positive=True),
            kf_initial_variance=r.number('learning.kf_initial_variance', positive=True))
        parameters = AdapterParameters(
            centres=centres, widths=widths, weights=weights, **gains,
            eta_gains=r.array('learning.eta_gains', (3,)), training=training, bounds=bounds,
            input_scale=r.number('network.input_scale_m_s', positive=True),
            max_abs_weight=r.number('max_abs_weight', positive=True),
            adaptation=_adaptation(r)).validate()
    except (AdapterError, NetworkError) as error:
        raise ArtifactError(f'{path}: {error}') from None
    provenance = data.get('provenance', {})
    if not isinstance(provenance, dict):
        r.fail('provenance', 'must be a mapping')
    return parameters, provenance
