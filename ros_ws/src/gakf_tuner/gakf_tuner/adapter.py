"""KF-RBFNN gain adapter: RBF plant identification drives the gradient update of K_P, K_I, K_D.

Pure core (numpy only). Per axis ``a`` in (x, y, theta) one RBF network
(:mod:`gakf_tuner.rbf`) identifies the plant from the robot's broadcast (Kalman
estimated) pose ``y`` and its command ``u``: it predicts the measured velocity
``v(k) = (y(k) - y(k-1)) / dt`` from ``x(k) = [u(k), v(k-1), u(k-1)] / s``
(``u(k)`` is the command applied during the step that ends at ``k``). Its
Jacobian ``J = d v / d u`` (clipped at >= 0: a wheel never drives the robot
backwards) gives the sensitivity of the output to the gains, and the gains take
a gradient step on ``E = eps(k)^2 / 2`` with ``eps = s_r - y`` (classic RBF
identification PID tuning; the paper's Fig. 7):

``dk_P = eta_P eps(k) J eps(k-1)``, ``dk_I = eta_I eps(k) J I(k-1)``,
``dk_D = eta_D eps(k) J d eps(k-1)``

where ``eps(k-1)``, its integral ``I`` and derivative are what the eq. 17
controller acted on when it computed ``u(k)``. Gains are clamped to their
bounds. A divergence guard resets an element whose state became non-finite or
whose weights exceed ``max_abs_weight`` to its initial parameters, and counts it.

That is the paper's law (:class:`AdaptationSettings` at its defaults). The robust law
(docs/ALGORITHMS.md, "Robust adaptation") changes four things, each an option:

* ``identification='gain'``: the network models the plant's gain on the command,
  ``v(k) = u(k) (1 + W . h(x(k)))`` (the kinematics of eq. 13-14 are known; what is
  unknown is how much of the commanded velocity the wheels deliver), and
  ``J = g_hat / g_used``, the identified gain over the one the controller divided by;
* ``feedforward_correction``: the identified model's steady-state gain at the current
  command, ``g_hat = 1 + W . h([u, u, u])`` (clipped to ``plant_gain_bounds``), is handed
  to the controller, which divides its command by it;
* ``plant_gain_estimate='instrument'``: the handed-over gain is not the network's but an
  instrumental-variable estimate shared by the three axes (a wheel radius or slip scales the
  three rows of eq. 14 alike): ``g = <z . v> / <z . u>`` over x and y, ``<>`` moving averages
  over ``plant_gain_time_constant``, with the instrument ``z`` the reference velocity the
  controller used for ``u(k)``. In closed loop the command carries the feedback of the
  estimate's noise, so regressing ``v`` on ``u`` (the network) is biased (measured: the heading
  axis at the upper bound 2 on the nominal robot under the paper's noise); the reference is
  correlated with ``u`` and not with this robot's noise. A robot whose reference does not move
  (``<z . u>`` below :data:`MIN_EXCITATION`) keeps its gain;
* ``dead_zone`` ``d``: the tracking error enters the gain step as
  ``sign(eps) max(|eps| - d, 0)``;
* ``increment_penalty`` ``lambda``: the criterion is ``E = eps^2/2 + lambda du^2/2``, so
  ``dk = eta (eps J - lambda du(k)) x(k-1)`` with ``x`` the error, integral or derivative;
* ``leakage`` ``sigma``: ``dk -= sigma dt (k - k_0)``, toward the initial gains;
* ``lead_rate`` ``gamma`` and ``initial_lead`` ``tau_0``: a feedforward lead ``tau`` per axis
  (the controller adds ``tau s_r_ddot`` to its feedforward, docs/ALGORITHMS.md) starts at
  ``tau_0`` and follows the gradient of the tracking error, ``dtau = gamma dt dz(eps) z``,
  clipped to ``lead_bounds``. ``z`` is the error's sensitivity to the lead: the reference
  acceleration through the closed loop's error dynamics, ``z = s / (s^2 + k_P s + k_I)
  s_r_ddot`` (a velocity error ``d`` in eq. 17's loop moves the error by that filter; the raw
  ``s_r_ddot`` would be up to 90 degrees off on a circle and drive the lead the wrong way).
  The regressor comes from the reference, not from a measured signal, so noise in the
  estimate enters the step linearly and averages out;
* ``lead_step='normalised'``: the lead is one value for the three axes (a motor lag delays
  every wheel alike) and its step is normalised by the regressor's power,
  ``dtau = gamma dt sum_xy eps z / (<|z_xy|^2> + z_min^2)`` (``<>`` a moving average over
  ``lead_time_constant``, ``z_min`` :data:`MIN_LEAD_EXCITATION`), so ``gamma`` (1/s) sets how
  fast the lead converges whatever the path's acceleration (the gradient step's speed scales
  with ``|z|^2``, small on a slow circle). No dead zone: the noise enters the step linearly
  and averages out, and a dead zone sized for the gains (mm) would freeze a lead whose
  error is a millimetre;
* ``noise_scale`` ``sigma_n`` and ``noise_time_constant`` ``T_n``: the loop's bandwidth follows
  the noise the pose filter sees. The filter's correction ``c(k) = y(k) - y(k-1) - dt g u(k)``
  (what the measurement moved the estimate by) is white when it comes from noise and slow when
  it comes from a model error, so ``n = EMA_{T_n}(|c(k) - c(k-1)|^2 / 2)`` over x and y
  estimates the noise's share of it. The controller gets ``(rho k_P, rho^2 k_I, rho k_D)``
  with ``rho = 1 / (1 + n / sigma_n^2)``: the loop's natural frequency scales by ``rho``,
  high gains without noise, a slower loop that averages the estimate's noise with it; the
  derivative, which passes the differenced noise straight through, scales with it.
  ``sigma_n = 0`` switches the schedule off;
* ``bandwidth_floor`` (with the schedule): ``rho`` never falls below ``K* / k_P`` with
  ``K* = sqrt(m / n)``, ``m = EMA_{T_n}(|Delta^2 s_r_dot|^2 / 12)`` over x and y the white
  noise of the reference velocity (a follower's feedforward is its leader's noisy command).
  A robot driven by a feedforward with white velocity noise of variance ``m`` and seen
  through an estimate whose per-step noise is ``n`` is a random walk observed in noise; the
  steady-state Kalman gain of that is ``alpha = dt sqrt(m / n)`` (for ``alpha << 1``), i.e.
  a loop bandwidth ``K* = sqrt(m / n)``: a lower ``k_P`` lets the feedforward's noise
  integrate. A leader's reference (the trajectory) is smooth, ``m ~ 0``, and the floor does
  nothing.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from gakf_tuner.rbf import NetworkError, RBFNetwork, TrainingSettings
from omni_robot.controller import MAX_LEAD
from omni_robot.kinematics import wrap_angle
from omni_robot.plant import check_time_step

AXES = ('x', 'y', 'theta')
GAIN_NAMES = ('kp', 'ki', 'kd')
#: Default gain bounds (lower, upper) per gain kind, the same for the three axes. With eq. 17's
#: backward-difference derivative and a plant ``e(k+1) = e(k) + dt g u(k)`` the error obeys
#: ``e(k+1) = (1 - g kp dt - g kd) e(k) + g kd e(k-1)``: ``g kd >= 1`` puts a pole on or outside
#: the unit circle. ``kd <= 0.5`` keeps that margin for a plant up to twice as fast as nominal.
DEFAULT_BOUNDS = {'kp': (0.5, 20.0), 'ki': (0.0, 5.0), 'kd': (0.0, 0.5)}
IDENTIFICATION = ('velocity', 'gain')
PLANT_GAIN_ESTIMATES = ('network', 'instrument')
#: ``<z . u>`` in (m/s)^2 below which the instrumental plant gain is held (a reference slower
#: than 1 cm/s identifies nothing).
MIN_EXCITATION = 1e-4
#: Relative difference of two step lengths up to which the noise schedule treats them as
#: consecutive ticks of one period.
REGULAR_STEP = 0.25
#: Tracking error (m, x and y) above which a step is a transient, not tracking: the noise
#: schedule takes no sample from it (5 cm, five times the paper's sensor noise; the chaos run's
#: "back in formation" bound).
NOISE_TRACKING_LIMIT = 0.05
#: ``z_min`` in m/s of the normalised lead step: a path whose lead sensitivity stays below it
#: (no acceleration to speak of) moves the lead by less than ``gamma dt |eps| / z_min``.
MIN_LEAD_EXCITATION = 1e-3
LEAD_STEPS = ('gradient', 'normalised')
#: Adapter arrays a step never changes (left out of a masked step's snapshot).
_CONSTANT_STATE = ('gain_low', 'gain_high', 'initial_gains')
#: The network's arrays a step changes (besides its eq. 9 momentum, ``_previous``).
_NETWORK_STATE = ('centres', 'widths', 'weights', 'weight_covariance')
#: Noise estimate (m^2) below which the bandwidth floor treats the estimate as noise-free.
MIN_NOISE = 1e-18
#: The adaptation coefficients that may differ per element of a batch (GA genes); all >= 0.
COEFFICIENTS = ('dead_zone', 'leakage', 'increment_penalty', 'lead_rate', 'initial_lead',
                'noise_scale')


class AdapterError(ValueError):
    """Raised for invalid adapter parameters (the message names the field)."""


@dataclass(frozen=True)
class AdaptationSettings:
    """How the gains adapt (the defaults are the paper's law; see the module docstring).

    Parameters
    ----------
    identification : str
        ``'velocity'`` (the paper: the network predicts the velocity from
        ``[u(k), v(k-1), u(k-1)]``) or ``'gain'`` (it models the gain on ``u(k)``).
    feedforward_correction : bool
        Hand the identified plant gain to the controller (needs ``'gain'``).
    plant_gain_bounds : tuple
        ``(lo, hi)`` the handed-over gain is clipped to.
    plant_gain_estimate : str
        ``'network'`` (the network's steady-state gain per axis) or ``'instrument'`` (one
        instrumental-variable gain for the three axes; needs ``feedforward_correction``).
    plant_gain_time_constant : float
        Averaging time in s of the instrumental estimate; > 0.
    dead_zone : float or numpy.ndarray
        Tracking error in m (rad for the heading) below which the error term of the
        gain step is zero; >= 0.
    leakage : float or numpy.ndarray
        ``sigma`` in 1/s pulling the gains back to their initial values; >= 0.
    increment_penalty : float or numpy.ndarray
        ``lambda`` in s weighting the command increment in the criterion; >= 0.
    lead_rate : float or numpy.ndarray
        ``gamma`` of the feedforward lead's step, in 1/(m^2) for the gradient step, in 1/s for
        the normalised one; >= 0 (0: fixed lead).
    initial_lead : float or numpy.ndarray
        ``tau_0`` in s, the lead before any adaptation.
    noise_scale : float or numpy.ndarray
        ``sigma_n`` in m: the filter-correction noise at which the bandwidth schedule halves
        ``k_P``; >= 0 (0: no schedule).
        These six may hold one value per element of a batch (the GA's genes).
    lead_bounds : tuple
        ``(lo, hi)`` in s the lead is clipped to.
    noise_time_constant : float
        ``T_n`` in s of the noise estimate's moving average; > 0.
    lead_step : str
        ``'gradient'`` (one lead per axis, ``dtau = gamma dt dz(eps) z``) or ``'normalised'``
        (one lead for the three axes, the step divided by the regressor's power).
    lead_time_constant : float
        Averaging time in s of the normalised step's regressor power; > 0.
    bandwidth_floor : bool
        Keep the noise schedule's bandwidth at or above what the reference velocity's noise
        needs (``K* = sqrt(m / n)``; needs a ``noise_scale`` to act).
    """

    identification: str = 'velocity'
    feedforward_correction: bool = False
    plant_gain_bounds: tuple = (0.5, 2.0)
    dead_zone: float = 0.0
    leakage: float = 0.0
    increment_penalty: float = 0.0
    lead_rate: float = 0.0
    initial_lead: float = 0.0
    lead_bounds: tuple = (0.0, 0.3)
    noise_scale: float = 0.0
    noise_time_constant: float = 1.0
    plant_gain_estimate: str = 'network'
    plant_gain_time_constant: float = 3.0
    lead_step: str = 'gradient'
    lead_time_constant: float = 2.0
    bandwidth_floor: bool = False

    def __post_init__(self):
        if self.identification not in IDENTIFICATION:
            raise AdapterError(f'adaptation.identification must be one of {IDENTIFICATION}, '
                               f'got {self.identification!r}')
        for name in ('feedforward_correction', 'bandwidth_floor'):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise AdapterError(f'adaptation.{name} must be true or false, got '
                                   f'{getattr(self, name)!r}')
        if self.feedforward_correction and self.identification != 'gain':
            raise AdapterError("adaptation.feedforward_correction needs identification 'gain'")
        lo, hi = self.plant_gain_bounds
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.1 <= lo <= 1.0 <= hi <= 10.0):
            raise AdapterError('adaptation.plant_gain_bounds must satisfy 0.1 <= lo <= 1 <= '
                               f'hi <= 10, got {[lo, hi]}')
        for name in COEFFICIENTS:
            value = np.asarray(getattr(self, name), dtype=float)
            if not (np.all(np.isfinite(value)) and np.all(value >= 0.0)):
                raise AdapterError(f'adaptation.{name} must be finite and >= 0, got '
                                   f'{value.tolist()!r}')
        lo, hi = self.lead_bounds
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi <= MAX_LEAD):
            raise AdapterError(f'adaptation.lead_bounds must satisfy 0 <= lo <= hi <= '
                               f'{MAX_LEAD:g}, got {[lo, hi]}')
        for name in ('noise_time_constant', 'plant_gain_time_constant', 'lead_time_constant'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise AdapterError(f'adaptation.{name} must be finite and > 0, got {value!r}')
        if self.plant_gain_estimate not in PLANT_GAIN_ESTIMATES:
            raise AdapterError(f'adaptation.plant_gain_estimate must be one of '
                               f'{PLANT_GAIN_ESTIMATES}, got {self.plant_gain_estimate!r}')
        if self.lead_step not in LEAD_STEPS:
            raise AdapterError(f'adaptation.lead_step must be one of {LEAD_STEPS}, got '
                               f'{self.lead_step!r}')
        if self.plant_gain_estimate == 'instrument' and not self.feedforward_correction:
            raise AdapterError("adaptation.plant_gain_estimate 'instrument' needs "
                               "feedforward_correction")
        initial = np.asarray(self.initial_lead, dtype=float)
        if np.any(initial < lo) or np.any(initial > hi):
            raise AdapterError(f'adaptation.initial_lead {initial.tolist()!r} outside '
                               f'adaptation.lead_bounds {[lo, hi]}')

    @property
    def adapts_lead(self):
        """Whether the lead adapts (a non-zero rate somewhere in the batch)."""
        return bool(np.any(np.asarray(self.lead_rate) > 0.0))

    @property
    def schedules_gains(self):
        """Whether the bandwidth follows the noise (a non-zero ``noise_scale`` somewhere)."""
        return bool(np.any(np.asarray(self.noise_scale) > 0.0))

    @property
    def uses_lead(self):
        """Whether the controller needs the lead (a non-zero one, or one that adapts)."""
        return self.adapts_lead or bool(np.any(np.asarray(self.initial_lead) > 0.0))

    def as_dict(self):
        """Plain-data form (the artifact's ``adaptation`` block)."""
        return {'identification': self.identification,
                'feedforward_correction': bool(self.feedforward_correction),
                'plant_gain_bounds': [float(v) for v in self.plant_gain_bounds],
                'dead_zone': float(self.dead_zone), 'leakage': float(self.leakage),
                'increment_penalty': float(self.increment_penalty),
                'lead_rate': float(self.lead_rate), 'initial_lead': float(self.initial_lead),
                'lead_bounds': [float(v) for v in self.lead_bounds],
                'noise_scale': float(self.noise_scale),
                'noise_time_constant': float(self.noise_time_constant),
                'plant_gain_estimate': self.plant_gain_estimate,
                'plant_gain_time_constant': float(self.plant_gain_time_constant),
                'lead_step': self.lead_step,
                'lead_time_constant': float(self.lead_time_constant),
                'bandwidth_floor': bool(self.bandwidth_floor)}


def dead_zone(error, width):
    """``sign(e) max(|e| - width, 0)``: the error with its smallest ``width`` removed."""
    return np.sign(error) * np.maximum(np.abs(error) - width, 0.0)


@dataclass(frozen=True)
class AdapterParameters:
    """Everything that defines a gain adapter (what the YAML artifact stores).

    Parameters
    ----------
    centres, widths, weights : numpy.ndarray
        Network parameters per axis, shapes (..., 3, m, 3), (..., 3, m), (..., 3, m).
    kp, ki, kd : numpy.ndarray, shape (..., 3)
        Initial gains.
    eta_gains : numpy.ndarray, shape (..., 3)
        Gain learning rates ``(eta_P, eta_I, eta_D)``.
    training : TrainingSettings
        Network learning settings (eq. 9 and the weight Kalman filter).
    bounds : dict
        ``{"kp": (lo, hi), "ki": ..., "kd": ...}``.
    input_scale : float
        Velocity scale ``s`` of the network inputs and output (m/s).
    max_abs_weight : float
        Divergence threshold on ``|W|``.
    adaptation : AdaptationSettings
        The gain law and its robustness options (default: the paper's law).
    """

    centres: np.ndarray
    widths: np.ndarray
    weights: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    eta_gains: np.ndarray
    training: TrainingSettings = field(default_factory=TrainingSettings)
    bounds: dict = field(default_factory=lambda: dict(DEFAULT_BOUNDS))
    input_scale: float = 1.0
    max_abs_weight: float = 1e3
    adaptation: AdaptationSettings = field(default_factory=AdaptationSettings)

    def validate(self):
        """Check shapes, finiteness and bounds; return ``self``.

        Raises
        ------
        AdapterError
        """
        try:
            RBFNetwork(self.centres, self.widths, self.weights, self.training)
        except NetworkError as error:
            raise AdapterError(str(error)) from None
        if np.shape(self.centres)[-3:-2] != (3,) or np.shape(self.centres)[-1] != 3:
            raise AdapterError(f'centres must have shape (..., 3 axes, m, 3 inputs), got '
                               f'{np.shape(self.centres)}')
        for gain in GAIN_NAMES:
            if gain not in self.bounds:
                raise AdapterError(f'bounds.{gain} is missing')
            lo, hi = self.bounds[gain]
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
                raise AdapterError(f'bounds.{gain} must be ordered finite 0 <= lo <= hi, '
                                   f'got {[lo, hi]}')
            values = np.asarray(getattr(self, gain), dtype=float)
            if values.shape[-1:] != (3,) or not np.all(np.isfinite(values)):
                raise AdapterError(f'{gain} must be 3 finite values, got {values.tolist()}')
            if np.any(values < lo) or np.any(values > hi):
                raise AdapterError(f'{gain} {values.tolist()} outside bounds.{gain} {[lo, hi]}')
        if self.bounds['kp'][0] <= 0.0:
            raise AdapterError('bounds.kp lower bound must be > 0 (eq. 17 needs K_P > 0)')
        eta = np.asarray(self.eta_gains, dtype=float)
        if eta.shape[-1:] != (3,) or not np.all(np.isfinite(eta)) or np.any(eta < 0):
            raise AdapterError(f'eta_gains must be 3 finite values >= 0, got {eta.tolist()}')
        if not (np.isfinite(self.input_scale) and self.input_scale > 0):
            raise AdapterError(f'input_scale must be > 0, got {self.input_scale!r}')
        if not (np.isfinite(self.max_abs_weight) and self.max_abs_weight > 0):
            raise AdapterError(f'max_abs_weight must be > 0, got {self.max_abs_weight!r}')
        if not isinstance(self.adaptation, AdaptationSettings):
            raise AdapterError('adaptation must be AdaptationSettings')
        return self


#: The per-element arrays of :class:`AdapterParameters`.
_PARAMETER_ARRAYS = ('centres', 'widths', 'weights', 'kp', 'ki', 'kd', 'eta_gains')


def batched_parameters(parameters, count):
    """``count`` copies of one adapter's ``parameters`` as one batch (leading axis), for a
    tuner adapting ``count`` robots with one :class:`GainAdapter`.

    Raises
    ------
    AdapterError
        If ``parameters`` is a batch already (its network or an adaptation coefficient has
        one value per element).
    """
    settings = parameters.adaptation
    if np.ndim(parameters.weights) != 2 or any(
            np.ndim(getattr(settings, name)) for name in COEFFICIENTS):
        raise AdapterError('batched_parameters needs the parameters of one adapter')
    return replace(parameters, **{
        name: np.repeat(np.asarray(getattr(parameters, name), dtype=float)[None], count, 0)
        for name in _PARAMETER_ARRAYS})


class GainAdapter:
    """Online KF-RBFNN tuning of eq. 17's diagonal gains (batched over leading dimensions).

    Parameters
    ----------
    parameters : AdapterParameters
        Initial state; kept for resets by the divergence guard.
    adapt : bool
        False keeps the initial gains (the fixed-gain baseline), while the network
        still identifies the plant.
    """

    def __init__(self, parameters, adapt=True):
        self.parameters = parameters.validate()
        self.adapt = adapt
        self.network = RBFNetwork(parameters.centres, parameters.widths, parameters.weights,
                                  parameters.training)
        self.batch_shape = self.network.weights.shape[:-2]
        lows = np.array([parameters.bounds[g][0] for g in GAIN_NAMES])
        highs = np.array([parameters.bounds[g][1] for g in GAIN_NAMES])
        self.gain_low, self.gain_high = lows[:, None], highs[:, None]
        self.reset_counts = np.zeros(self.batch_shape, dtype=int)
        self.reset()

    def reset(self, mask=None):
        """Return to the initial parameters (all elements, or where ``mask`` is True)."""
        p = self.parameters
        initial_gains = np.broadcast_to(np.stack([p.kp, p.ki, p.kd], axis=-2),
                                        self.batch_shape + (3, 3)).astype(float)
        if mask is None:
            self.network.reset(p.centres, p.widths, p.weights)
            self.gains = initial_gains.copy()
            self.initial_gains = initial_gains
            shape = self.batch_shape + (3,)
            self.plant_gain = np.ones(shape)
            self.lead = self._initial_lead()
            self.lead_sensitivity = np.zeros(shape)
            self.lead_sensitivity_integral = np.zeros(shape)
            self.lead_excitation = np.zeros(self.batch_shape)
            self.fresh = np.ones(self.batch_shape, dtype=bool)
            self.previous_pose = np.zeros(shape)
            self.previous_command = np.zeros(shape)
            self.previous_velocity = np.zeros(shape)
            self.previous_error = np.zeros(shape)
            self.previous_integral = np.zeros(shape)
            self.previous_derivative = np.zeros(shape)
            self.noise_variance = np.zeros(self.batch_shape)
            self.previous_correction = np.zeros(self.batch_shape + (2,))
            self.correction_valid = np.zeros(self.batch_shape, dtype=bool)
            self.previous_dt = np.full(self.batch_shape, np.nan)
            self.instrument_moments = np.zeros(self.batch_shape + (2,))
            self.reference_noise = np.zeros(self.batch_shape)
            self.reference_history = np.zeros(self.batch_shape + (2, 2))
            self.reference_history_length = np.zeros(self.batch_shape, dtype=int)
            return
        fresh = RBFNetwork(p.centres, p.widths, p.weights, p.training)
        net = self.network
        axis_mask = mask[..., None, None]
        net.centres = np.where(axis_mask[..., None], fresh.centres, net.centres)
        net.widths = np.where(axis_mask, fresh.widths, net.widths)
        net.weights = np.where(axis_mask, fresh.weights, net.weights)
        net.weight_covariance = np.where(axis_mask[..., None], fresh.weight_covariance,
                                         net.weight_covariance)
        # A reset individual forgets its eq. 9 momentum; the others keep theirs.
        old_c, old_b, old_w = net._previous
        net._previous = (np.where(axis_mask[..., None], net.centres, old_c),
                         np.where(axis_mask, net.widths, old_b),
                         np.where(axis_mask, net.weights, old_w))
        self.gains = np.where(mask[..., None, None], initial_gains, self.gains)
        self.plant_gain = np.where(mask[..., None], 1.0, self.plant_gain)
        self.lead = np.where(mask[..., None], self._initial_lead(), self.lead)
        self.lead_sensitivity = np.where(mask[..., None], 0.0, self.lead_sensitivity)
        self.lead_sensitivity_integral = np.where(mask[..., None], 0.0,
                                                  self.lead_sensitivity_integral)
        self.lead_excitation = np.where(mask, 0.0, self.lead_excitation)

    def interrupt(self, mask=None):
        """Forget the previous sample (the samples have a gap), of every element or where
        ``mask`` is True: the next :meth:`step` of those only starts the differences again,
        and no noise sample spans the gap. What was learned (gains, network, plant gain,
        lead, noise estimates) stays."""
        mask = np.ones(self.batch_shape, dtype=bool) if mask is None \
            else np.broadcast_to(np.asarray(mask, dtype=bool), self.batch_shape)
        self.fresh = self.fresh | mask
        self.previous_dt = np.where(mask, np.nan, self.previous_dt)
        self.previous_derivative = np.where(mask[..., None], 0.0, self.previous_derivative)
        self.correction_valid = self.correction_valid & ~mask
        self.reference_history_length = np.where(mask, 0, self.reference_history_length)

    @property
    def resets(self):
        """Divergence-guard resets so far, all elements together."""
        return int(np.sum(self.reset_counts))

    def _state(self):
        """Every array the steps change (the adapter's and its network's), by name."""
        net = self.network
        state = {name: value for name, value in vars(self).items()
                 if isinstance(value, np.ndarray) and name not in _CONSTANT_STATE}
        state.update({f'network.{name}': getattr(net, name) for name in _NETWORK_STATE})
        state['network._previous'] = net._previous
        return state

    def _restore(self, state, where):
        """Put ``state`` (from :meth:`_state`) back where ``where`` (batch shape) is True."""
        def merged(old, new):
            keep = where.reshape(where.shape + (1,) * (np.ndim(new) - where.ndim))
            return np.where(keep, old, new)
        for name, old in state.items():
            owner, attribute = (self.network, name[8:]) if name.startswith('network.') \
                else (self, name)
            new = getattr(owner, attribute)
            setattr(owner, attribute, tuple(merged(o, n) for o, n in zip(old, new))
                    if isinstance(old, tuple) else merged(old, new))

    def _initial_lead(self):
        initial = np.asarray(self.parameters.adaptation.initial_lead, dtype=float)[..., None]
        return np.broadcast_to(initial, self.batch_shape + (3,)).astype(float)

    @property
    def bandwidth_factor(self):
        """``rho = 1 / (1 + n / sigma_n^2)`` of the noise schedule, shape (...); 1 without it.
        With ``bandwidth_floor`` at least ``sqrt(m / n) / k_P`` (``k_P`` the mean of x and y),
        at most 1."""
        settings = self.parameters.adaptation
        scale = np.asarray(settings.noise_scale, dtype=float)
        safe = np.where(scale > 0.0, scale, 1.0)
        rho = 1.0 / (1.0 + self.noise_variance / safe ** 2)
        if settings.bandwidth_floor:
            floor = np.sqrt(self.reference_noise / np.maximum(self.noise_variance, MIN_NOISE)) \
                / np.mean(self.gains[..., 0, :2], axis=-1)
            rho = np.minimum(np.maximum(rho, floor), 1.0)
        return np.where(scale > 0.0, rho, 1.0)

    def _schedule(self):
        """Per gain kind the factor ``(rho, rho^2, rho)`` the controller's gains carry,
        shape (..., 3, 1)."""
        rho = self.bandwidth_factor[..., None, None]
        return np.concatenate([rho, rho ** 2, rho], axis=-2)

    @property
    def applied_gains(self):
        """The gains the controller uses, ``[[rho k_P], [rho^2 k_I], [rho k_D]]`` per axis."""
        return self.gains * self._schedule()

    @property
    def kp(self):
        """K_P diagonal the controller uses, shape (..., 3)."""
        return self.applied_gains[..., 0, :]

    @property
    def ki(self):
        """K_I diagonal the controller uses, shape (..., 3)."""
        return self.applied_gains[..., 1, :]

    @property
    def kd(self):
        """K_D diagonal the controller uses, shape (..., 3)."""
        return self.applied_gains[..., 2, :]

    def step(self, pose, command, reference_pose, dt, saturated=False,
             reference_acceleration=None, reference_velocity=None, mask=None):
        """Identify the plant on the newest sample and take one gain step.

        An element's first sample (or its first after :meth:`interrupt`) only starts the
        differences. With ``mask``, the elements where it is False keep their whole state
        (one tuner steps the robots that have a new sample as one batch).

        Parameters
        ----------
        pose : array_like, shape (..., 3)
            Estimated pose ``y(k)`` (the broadcast).
        command : array_like, shape (..., 3)
            World-frame command ``u(k)`` applied during the step ending at ``k``.
        reference_pose : array_like, shape (..., 3)
            ``s_r(k)``.
        dt : float or array_like, shape (...)
            Step in s (one per element, or one for all).
        saturated : bool or array_like of bool, shape (...)
            Whether the wheel limit scaled ``u(k)`` down: the controller then held its
            integral (conditional integration), and so does the adapter's copy of it.
        reference_acceleration : array_like, shape (..., 3), optional
            The ``s_r_ddot`` the controller weighted by the lead in ``u(k)``; without it
            (or with ``lead_rate`` 0) the lead does not adapt.
        reference_velocity : array_like, shape (..., 3), optional
            The feedforward ``s_r_dot`` of ``u(k)``: the instrument of
            ``plant_gain_estimate='instrument'`` (without it that estimate holds).
        mask : array_like of bool, shape (...), optional
            The elements that take this sample (default: all).

        Returns
        -------
        numpy.ndarray, shape (..., 3, 3)
            Gains ``[[kp], [ki], [kd]]`` per axis for the controller from now on (the noise
            schedule applied, :attr:`applied_gains`; the plant gain for the controller is
            :attr:`plant_gain`).
        """
        dt = np.asarray(dt, dtype=float)
        for value in np.ravel(dt):
            check_time_step(float(value))
        pose = np.broadcast_to(np.asarray(pose, dtype=float), self.batch_shape + (3,))
        command = np.broadcast_to(np.asarray(command, dtype=float), self.batch_shape + (3,))
        error = np.asarray(reference_pose, dtype=float) - pose
        error[..., 2] = wrap_angle(error[..., 2])
        mask = np.ones(self.batch_shape, dtype=bool) if mask is None \
            else np.broadcast_to(np.asarray(mask, dtype=bool), self.batch_shape)
        starting, stepping = mask & self.fresh, mask & ~self.fresh
        if np.any(stepping):
            before = None if np.all(stepping) else self._state()
            self._advance(pose, command, error, dt, saturated, reference_acceleration,
                          reference_velocity)
            if before is not None:
                self._restore(before, ~stepping)
            self._guard()
        if np.any(starting):
            column = starting[..., None]
            self.previous_pose = np.where(column, pose, self.previous_pose)
            self.previous_command = np.where(column, command, self.previous_command)
            self.previous_error = np.where(column, error, self.previous_error)
        self.fresh = self.fresh & ~mask
        return self.applied_gains

    def _advance(self, pose, command, error, dt, saturated, reference_acceleration,
                 reference_velocity):
        """One step of every element (:meth:`step` keeps it where it is masked out)."""
        column = dt[..., None]  # dt is a scalar or one per element
        # The integral u(k) used: eq. 17's, held where the command saturated.
        held = np.asarray(saturated, dtype=bool)[..., None]
        self.previous_integral = np.where(held, self.previous_integral,
                                          self.previous_integral + self.previous_error * column)
        velocity = pose - self.previous_pose
        velocity[..., 2] = wrap_angle(velocity[..., 2])
        velocity /= column
        settings = self.parameters.adaptation
        regular = self._regular_step(dt)
        scale = self.parameters.input_scale
        x = np.stack([command, self.previous_velocity, self.previous_command], axis=-1) / scale
        predicted_gain = self.plant_gain  # what u(k) was divided by and the filter predicted with
        if settings.identification == 'gain':
            self.network.train(x, velocity / scale, regressor=command / scale)
            sensitivity = np.maximum(self.network.gain(x), 0.0) / self.plant_gain
        else:
            self.network.train(x, velocity / scale)
            sensitivity = np.maximum(self.network.jacobian(x)[..., 0], 0.0)
        if self.adapt:
            if reference_acceleration is not None and settings.adapts_lead:
                self._lead_step(error, np.asarray(reference_acceleration, dtype=float), dt)
            self._gain_step(error, sensitivity, command - self.previous_command, dt)
            if settings.feedforward_correction and settings.plant_gain_estimate == 'network':
                # The model's steady-state gain at this command (u(k) = u(k-1) = v(k-1)): what
                # a held command delivers, free of the one-step (lag) dynamics it also fits.
                identified = self.network.gain(np.stack([command] * 3, axis=-1) / scale)
                self.plant_gain = np.clip(identified, *settings.plant_gain_bounds)
            elif settings.feedforward_correction and reference_velocity is not None:
                self._instrument_step(velocity, command, np.asarray(reference_velocity, float),
                                      dt, regular)
            if settings.schedules_gains:
                transient = np.asarray(saturated, dtype=bool) | (
                    np.hypot(error[..., 0], error[..., 1]) > NOISE_TRACKING_LIMIT)
                self._noise_step(velocity, command, predicted_gain, dt, regular, transient)
                if settings.bandwidth_floor and reference_velocity is not None:
                    self._reference_noise_step(np.asarray(reference_velocity, dtype=float), dt,
                                               regular, transient)
        difference = error - self.previous_error
        difference[..., 2] = wrap_angle(difference[..., 2])
        self.previous_derivative = difference / column
        self.previous_pose, self.previous_command = pose.copy(), command.copy()
        self.previous_velocity, self.previous_error = velocity, error

    def _regular_step(self, dt):
        """Per element, whether this step and the previous one have the same period (within
        :data:`REGULAR_STEP`), i.e. follow each other without a gap (never after a start)."""
        with np.errstate(invalid='ignore'):
            regular = np.abs(dt - self.previous_dt) <= REGULAR_STEP * self.previous_dt
        self.previous_dt = np.broadcast_to(dt, self.batch_shape).astype(float)
        return regular

    def _instrument_step(self, velocity, command, reference_velocity, dt, regular):
        """``g = <z . v> / <z . u>`` over x and y (moving averages over
        ``plant_gain_time_constant``), clipped, for all three axes; held while ``<z . u>`` is
        below :data:`MIN_EXCITATION`. Only ``regular`` steps (:meth:`_regular_step`) make a
        sample."""
        dt = np.asarray(dt, dtype=float)
        settings = self.parameters.adaptation
        z = reference_velocity[..., :2]
        samples = np.stack([np.sum(z * velocity[..., :2], axis=-1),
                            np.sum(z * command[..., :2], axis=-1)], axis=-1)
        blend = np.minimum(dt / settings.plant_gain_time_constant, 1.0)[..., None]
        self.instrument_moments = np.where(
            np.asarray(regular)[..., None], self.instrument_moments + blend * (
                samples - self.instrument_moments), self.instrument_moments)
        numerator, denominator = self.instrument_moments[..., 0], self.instrument_moments[..., 1]
        excited = denominator > MIN_EXCITATION
        ratio = numerator / np.where(excited, denominator, 1.0)
        gain = np.where(excited, np.clip(ratio, *settings.plant_gain_bounds),
                        self.plant_gain[..., 0])
        self.plant_gain = np.repeat(gain[..., None], 3, axis=-1)

    def _noise_step(self, velocity, command, predicted_gain, dt, regular, transient):
        """Advance ``n``: the moving average of ``|c(k) - c(k-1)|^2 / 2`` over x and y, with
        ``c(k) = dt (v(k) - g u(k))`` the filter's correction (``g`` the plant gain the filter
        predicted with).

        Only two consecutive steps of the same period (within :data:`REGULAR_STEP`) make a
        sample: across a gap (lost messages, a hold the tuner skipped) ``c`` spans several
        ticks and one command, and its jump is not noise. Nor does a ``transient`` step
        (saturated wheels, or a tracking error above :data:`NOISE_TRACKING_LIMIT`: recovering,
        not tracking), nor the step after one.
        """
        dt = np.asarray(dt, dtype=float)
        correction = dt[..., None] * (velocity[..., :2]
                                      - predicted_gain[..., :2] * command[..., :2])
        sample = 0.25 * np.sum((correction - self.previous_correction) ** 2, axis=-1)
        blend = np.minimum(dt / self.parameters.adaptation.noise_time_constant, 1.0)
        self.noise_variance = np.where(
            regular & self.correction_valid & ~transient,
            self.noise_variance + blend * (sample - self.noise_variance), self.noise_variance)
        self.previous_correction = correction
        self.correction_valid = ~transient

    def _reference_noise_step(self, reference_velocity, dt, regular, transient):
        """Advance ``m``: the moving average of ``|z(k) - 2 z(k-1) + z(k-2)|^2 / 12`` over x
        and y, ``z`` the reference velocity (white noise of variance ``m`` per axis gives
        ``m``: the second difference has variance ``6 m``; a smooth reference gives ~0).
        Three consecutive ticks make a sample, none of them a transient (as for ``n``)."""
        dt = np.asarray(dt, dtype=float)
        previous, before = self.reference_history[..., 0, :], self.reference_history[..., 1, :]
        z = np.broadcast_to(reference_velocity[..., :2], previous.shape)
        length = self.reference_history_length
        sample = np.sum((z - 2.0 * previous + before) ** 2, axis=-1) / 12.0
        blend = np.minimum(dt / self.parameters.adaptation.noise_time_constant, 1.0)
        self.reference_noise = np.where(regular & (length >= 2) & ~transient,
                                        self.reference_noise + blend * (
                                            sample - self.reference_noise),
                                        self.reference_noise)
        length = np.where(regular, np.minimum(length + 1, 2), 1)
        self.reference_history_length = np.where(transient, 0, length)
        self.reference_history = np.stack([z, previous], axis=-2)

    def _gain_step(self, error, sensitivity, increment, dt):
        """``dk = eta (dz(eps) J - lambda du) x(k-1) - sigma dt (k - k_0)``, clipped; with the
        noise schedule the step on ``k_P``, ``k_I`` and ``k_D`` carries ``rho``, ``rho^2`` and
        ``rho`` (the chain rule through the gains the controller used)."""
        dt = np.asarray(dt, dtype=float)
        settings = self.parameters.adaptation
        # Each coefficient is a scalar or one value per element of the batch (GA genes).
        zone, penalty, leakage = (np.asarray(getattr(settings, name), dtype=float)[..., None]
                                  for name in ('dead_zone', 'increment_penalty', 'leakage'))
        drive = dead_zone(error, zone) * sensitivity - penalty * increment
        step = drive[..., None, :] * np.stack(
            [self.previous_error, self.previous_integral, self.previous_derivative], axis=-2)
        eta = np.asarray(self.parameters.eta_gains, dtype=float)[..., :, None]
        if settings.schedules_gains:
            step = step * self._schedule()
        leak = leakage[..., None] * dt[..., None, None] * (self.gains - self.initial_gains)
        self.gains = np.clip(self.gains + eta * step - leak, self.gain_low, self.gain_high)

    def _lead_step(self, error, acceleration, dt):
        """``dtau = gamma dt dz(eps) z`` (per axis) or, normalised, ``dtau = gamma dt
        sum_xy eps z / (<|z_xy|^2> + z_min^2)`` (the three axes alike), clipped to the lead
        bounds.

        ``z`` (:attr:`lead_sensitivity`) is advanced first by one semi-implicit Euler step of
        ``z' = s_r_ddot - k_P z - k_I w``, ``w' = z`` with the gains ``u(k)`` used.
        """
        dt = np.asarray(dt, dtype=float)
        settings = self.parameters.adaptation
        kp, ki = self.kp, self.ki
        column = dt[..., None]
        z = self.lead_sensitivity + column * (acceleration - kp * self.lead_sensitivity
                                              - ki * self.lead_sensitivity_integral)
        self.lead_sensitivity = z
        self.lead_sensitivity_integral = self.lead_sensitivity_integral + column * z
        zone, rate = (np.asarray(getattr(settings, name), dtype=float)[..., None]
                      for name in ('dead_zone', 'lead_rate'))
        if settings.lead_step == 'normalised':
            blend = np.minimum(dt / settings.lead_time_constant, 1.0)
            power = np.sum(z[..., :2] ** 2, axis=-1)
            self.lead_excitation = self.lead_excitation + blend * (power - self.lead_excitation)
            normalised = np.sum(error[..., :2] * z[..., :2], axis=-1) / (
                self.lead_excitation + MIN_LEAD_EXCITATION ** 2)
            drive = np.repeat(normalised[..., None], 3, axis=-1)
        else:
            drive = dead_zone(error, zone) * z
        self.lead = np.clip(self.lead + rate * column * drive, *settings.lead_bounds)

    def _guard(self):
        net = self.network
        finite = (np.all(np.isfinite(net.weights), axis=(-1, -2))
                  & np.all(np.isfinite(net.centres), axis=(-1, -2, -3))
                  & np.all(np.isfinite(net.widths), axis=(-1, -2))
                  & np.all(np.isfinite(self.gains), axis=(-1, -2)))
        bounded = np.all(np.abs(np.nan_to_num(net.weights, nan=np.inf))
                         <= self.parameters.max_abs_weight, axis=(-1, -2))
        diverged = ~(finite & bounded)
        if np.any(diverged):
            self.reset_counts = self.reset_counts + diverged
            self.reset(mask=diverged)
