"""Gaussian RBF network with online training (paper eq. 3-4, 8-9) and a Kalman-filter weight update.

Pure core (numpy only). One network has ``n`` inputs, ``m`` hidden Gaussian
units and one linear output:

* eq. 4: ``h_j = exp(-||x - C_j||^2 / (2 b_j^2))``
* eq. 3: ``y_m = sum_j w_j h_j``
* eq. 8-9: gradient steps on ``J = (y - y_m)^2 / 2`` with learning rate ``eta`` and
  momentum ``zeta`` for centres ``C`` and widths ``b`` (and, in the gradient
  baseline, for the weights ``W``);
* KF-RBFNN: the output is linear in ``W``, so ``W`` is the state of a Kalman
  filter with random-walk model ``W(k) = W(k-1) + q`` and measurement
  ``y(k) = h(k)^T W(k) + r`` (DESIGN.md's reading of §2.3).
* Gain model (our extension, docs/ALGORITHMS.md): given a regressor ``u`` the
  network models a gain, ``y_m = u (1 + W . h(x))``; it is still linear in ``W``
  (measurement row ``u h``), so the same Kalman filter and eq. 9 steps apply with
  the output's derivatives multiplied by ``u``.

All arrays broadcast over a leading batch shape (population x axes).
"""

from dataclasses import dataclass

import numpy as np

WEIGHT_TRAINING = ('kf', 'gradient')
#: Smallest width a training step may leave (inputs are scaled to about +-1).
MIN_WIDTH = 1e-2


class NetworkError(ValueError):
    """Raised for network parameters of the wrong shape, non-finite, or widths <= 0."""


@dataclass(frozen=True)
class TrainingSettings:
    """Learning settings of eq. 9 and of the Kalman weight filter.

    Parameters
    ----------
    eta : float
        Learning rate of centres and widths (and of weights in the gradient baseline).
    momentum : float
        Momentum factor ``zeta`` of eq. 9.
    weight_training : str
        ``'kf'`` (Kalman-trained weights, the KF-RBFNN) or ``'gradient'`` (eq. 9 baseline).
    kf_process_noise : float
        Random-walk variance ``q`` added to the weight covariance per step.
    kf_measurement_noise : float
        Variance ``r`` of the identification target.
    kf_initial_variance : float
        Initial weight covariance ``P(0) = p0 I``.
    """

    eta: float = 0.05
    momentum: float = 0.05
    weight_training: str = 'kf'
    kf_process_noise: float = 1e-4
    kf_measurement_noise: float = 1e-2
    kf_initial_variance: float = 1.0

    def __post_init__(self):
        if self.weight_training not in WEIGHT_TRAINING:
            raise NetworkError(f'weight_training must be one of {WEIGHT_TRAINING}, '
                               f'got {self.weight_training!r}')
        for name in ('eta', 'momentum', 'kf_process_noise'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise NetworkError(f'{name} must be finite and >= 0, got {value!r}')
        for name in ('kf_measurement_noise', 'kf_initial_variance'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise NetworkError(f'{name} must be finite and > 0, got {value!r}')


def check_parameters(centres, widths, weights):
    """Validate network parameters; return them as float arrays.

    Parameters
    ----------
    centres : array_like, shape (..., m, n)
    widths : array_like, shape (..., m)
    weights : array_like, shape (..., m)

    Raises
    ------
    NetworkError
        Naming ``centres``, ``widths`` or ``weights``.
    """
    centres = np.array(centres, dtype=float)
    widths = np.array(widths, dtype=float)
    weights = np.array(weights, dtype=float)
    if centres.ndim < 2:
        raise NetworkError(f'centres must have shape (..., m, n), got {centres.shape}')
    if widths.shape != centres.shape[:-1]:
        raise NetworkError(f'widths must have shape {centres.shape[:-1]}, got {widths.shape}')
    if weights.shape != centres.shape[:-1]:
        raise NetworkError(f'weights must have shape {centres.shape[:-1]}, got {weights.shape}')
    for name, array in (('centres', centres), ('widths', widths), ('weights', weights)):
        if not np.all(np.isfinite(array)):
            raise NetworkError(f'{name} must be finite')
    if not np.all(widths > 0.0):
        raise NetworkError('widths must be > 0')
    return centres, widths, weights


def hidden_layer(x, centres, widths):
    """Eq. 4: Gaussian activations ``h`` of shape (..., m) for inputs ``x`` of shape (..., n)."""
    distance2 = np.sum((x[..., None, :] - centres) ** 2, axis=-1)
    return np.exp(-distance2 / (2.0 * widths ** 2))


def output(x, centres, widths, weights):
    """Eq. 3: ``y_m = W . h(x)``; returns ``(y_m, h)``."""
    h = hidden_layer(x, centres, widths)
    return np.sum(weights * h, axis=-1), h


def input_jacobian(x, centres, widths, weights, h=None):
    """``d y_m / d x`` of shape (..., n): ``sum_j w_j h_j (C_j - x) / b_j^2``."""
    if h is None:
        h = hidden_layer(x, centres, widths)
    coefficient = weights * h / widths ** 2
    return np.sum(coefficient[..., None] * (centres - x[..., None, :]), axis=-2)


class RBFNetwork:
    """An online-trained RBF network (batched).

    Parameters
    ----------
    centres, widths, weights : array_like
        Initial parameters, see :func:`check_parameters`.
    settings : TrainingSettings
    """

    def __init__(self, centres, widths, weights, settings=TrainingSettings()):
        self.settings = settings
        self.reset(centres, widths, weights)

    def reset(self, centres, widths, weights):
        """Restart from the given parameters (momentum memory and weight covariance too)."""
        self.centres, self.widths, self.weights = check_parameters(centres, widths, weights)
        self._previous = (self.centres.copy(), self.widths.copy(), self.weights.copy())
        m = self.weights.shape[-1]
        self.weight_covariance = np.broadcast_to(
            self.settings.kf_initial_variance * np.eye(m), self.weights.shape + (m,)).copy()

    def predict(self, x):
        """Network output ``y_m`` for inputs ``x`` (..., n)."""
        return output(np.asarray(x, dtype=float), self.centres, self.widths, self.weights)[0]

    def jacobian(self, x):
        """``d y_m / d x`` at ``x``, shape (..., n)."""
        return input_jacobian(np.asarray(x, dtype=float), self.centres, self.widths, self.weights)

    def gain(self, x):
        """``1 + W . h(x)``: the gain the network models at ``x`` (see :meth:`train`)."""
        return 1.0 + self.predict(x)

    def train(self, x, target, regressor=None):
        """One online step on the sample ``(x, target)``; returns the prior error ``y - y_m``.

        Centres and widths follow eq. 9 (gradient of eq. 8 plus momentum); weights
        follow eq. 9 too in the gradient baseline, or the Kalman filter in the KF-RBFNN.
        With ``regressor`` ``u`` the model is the gain model ``y_m = u (1 + W . h)``:
        every derivative of ``y_m`` with respect to ``C``, ``b`` and ``W`` carries the factor ``u``.
        """
        s = self.settings
        x = np.asarray(x, dtype=float)
        prediction, h = output(x, self.centres, self.widths, self.weights)
        factor = 1.0
        if regressor is not None:
            factor = np.asarray(regressor, dtype=float)
            prediction = factor * (1.0 + prediction)
        error = np.asarray(target, dtype=float) - prediction
        diff = x[..., None, :] - self.centres
        distance2 = np.sum(diff ** 2, axis=-1)
        common = (error * factor)[..., None] * self.weights * h
        delta_c = common[..., None] * diff / self.widths[..., None] ** 2
        delta_b = common * distance2 / self.widths ** 3
        old_c, old_b, old_w = self._previous
        new_c = self.centres + s.eta * delta_c + s.momentum * (self.centres - old_c)
        new_b = self.widths + s.eta * delta_b + s.momentum * (self.widths - old_b)
        row = h * np.asarray(factor)[..., None] if regressor is not None else h
        if s.weight_training == 'kf':
            new_w = self._kalman_weights(row, error)
        else:
            new_w = (self.weights + s.eta * error[..., None] * row
                     + s.momentum * (self.weights - old_w))
        self._previous = (self.centres, self.widths, self.weights)
        # Widths stay positive: a gradient step cannot take a width below MIN_WIDTH.
        self.centres, self.widths, self.weights = new_c, np.maximum(new_b, MIN_WIDTH), new_w
        return error

    def _kalman_weights(self, h, error):
        s = self.settings
        prior = self.weight_covariance + s.kf_process_noise * np.eye(h.shape[-1])
        ph = np.einsum('...ij,...j->...i', prior, h)
        innovation_variance = np.sum(h * ph, axis=-1) + s.kf_measurement_noise
        gain = ph / innovation_variance[..., None]
        # Joseph form for a scalar measurement: (I - K h^T) P (I - K h^T)^T + r K K^T.
        residual = np.eye(h.shape[-1]) - gain[..., :, None] * h[..., None, :]
        covariance = residual @ prior @ np.swapaxes(residual, -1, -2)
        covariance += s.kf_measurement_noise * gain[..., :, None] * gain[..., None, :]
        self.weight_covariance = 0.5 * (covariance + np.swapaxes(covariance, -1, -2))
        return self.weights + gain * error[..., None]
