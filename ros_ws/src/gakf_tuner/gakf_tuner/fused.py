"""The GA fitness's closed loop fused into one compiled kernel (numba), for the population.

:func:`gakf_tuner.training.simulate` advances the robots with the cores the nodes run
(:class:`omni_robot.robot_core.RobotCore`, :class:`gakf_tuner.adapter.GainAdapter`), one numpy
call per operation per step: ~150 calls per closed-loop step whatever the population, so the
Python overhead bounds it (the paper budget took 233 s). This module is the same step written
out element by element and compiled, one individual per loop iteration and the population
spread over the cores: eq. 17 (controller with the wheel limit and conditional integration),
eq. 12-14 (plant with motor lag), the pose Kalman filter, eq. 3-4, 8-9 (RBF identification,
Kalman-trained weights) and the gain step, the divergence guard, and eq. 11's squared error.

It is a transcription, not a second design: ``test_fused.py`` holds it to the per-individual
reference (:func:`gakf_tuner.training.evaluate_individually`, i.e. the node cores) at
``rtol=1e-12`` on random chromosomes, on saturating and diverging ones, both weight trainings
and with adaptation off. It covers the noise-free training scenario the GA scores (noise off
makes the fitness deterministic); :func:`supports` says when, and
:func:`gakf_tuner.training.evaluate_population` falls back to the numpy path otherwise.

The pose filter is per axis, as :class:`omni_robot.pose_filter.PoseKalmanFilter` is (its
``Q``, ``R`` and ``P(0)`` are diagonal, so its covariance stays diagonal); one rewriting is
exact: the weight filter's Joseph form for a scalar measurement is expanded into outer products
(:func:`_train_axis`).
"""

import math

import numpy as np

from gakf_tuner.adapter import (MIN_EXCITATION, MIN_LEAD_EXCITATION, MIN_NOISE,
                                NOISE_TRACKING_LIMIT)
from gakf_tuner.rbf import MIN_WIDTH

try:
    from numba import njit, prange
except ImportError:  # the numpy path still works without it
    njit, prange = None, range


def available():
    """Whether numba is installed (the kernel compiles on first use, cached on disk)."""
    return njit is not None


def supports(scenario, config):
    """Whether the kernel reproduces ``scenario``: numba present and control on the estimate
    (``config`` is the scenario's RobotConfig). Noise is supported: it comes in as pre-drawn
    standard normals (:class:`gakf_tuner.training.NoiseTape`)."""
    return available() and config.control_on == 'estimate'


def _jit(**options):
    """``numba.njit``, cached on disk, or the plain function without numba.

    ``error_model='numpy'``: a division by zero gives inf or nan as in the numpy path (which
    the divergence guard then catches) instead of raising, and spares a check per division.
    """
    def decorate(function):
        if njit is None:
            return function
        return njit(cache=True, error_model='numpy', **options)(function)
    return decorate


@_jit()
def _wrap(angle):
    # omni_robot.kinematics.wrap_angle: pi - mod(pi - a, 2 pi), Python's float % as numpy's.
    return math.pi - ((math.pi - angle) % (2.0 * math.pi))


@_jit()
def _clip(value, low, high):
    # numpy.clip: min(max(value, low), high)
    return min(max(value, low), high)


@_jit()
def _activation(a, j, x, centres, widths):
    """Eq. 4: hidden unit ``j`` of axis ``a``'s network at ``x``."""
    distance2 = 0.0
    for n in range(3):
        distance2 += (x[n] - centres[a, j, n]) ** 2
    return math.exp(-distance2 / (2.0 * widths[a, j] ** 2))


@_jit()
def _rbf_activations(a, x, centres, widths, h):
    """Eq. 4: the Gaussian activations of axis ``a``'s network at ``x`` into ``h``."""
    for j in range(widths.shape[1]):
        h[j] = _activation(a, j, x, centres, widths)


@_jit()
def _train_axis(a, x, target, factor, network, memory, cov, work, settings):
    """One eq. 8-9 step of axis ``a``'s network (weights by the Kalman filter or eq. 9).

    ``factor`` is 1 for the paper's velocity model (``y_m = W . h``) and the regressor ``u``
    for the gain model (``y_m = u (1 + W . h)``): every derivative of ``y_m`` carries it.

    ``network`` and ``memory`` are ``(centres, widths, weights)`` now and one step ago (eq. 9's
    momentum), updated in place; ``cov`` the axis's weight covariance; ``work`` the arrays
    ``(h, new_c, new_b, new_w, ph)``; ``settings`` is :func:`fitness`'s array (eta, momentum,
    q, r, Kalman or not, ...). Indexing whole arrays, never slicing, keeps numba from creating
    (and reference-counting) array views in the inner loop.
    """
    c, b, w = network
    old_c, old_b, old_w = memory
    h, new_c, new_b, new_w, ph = work
    eta, momentum, q, r, kalman = settings[0], settings[1], settings[2], settings[3], settings[4]
    m = b.shape[1]
    gain_model = settings[8] > 0.5
    _rbf_activations(a, x, c, b, h)
    prediction = 0.0
    for j in range(m):
        prediction += w[a, j] * h[j]
    if gain_model:
        prediction = factor * (1.0 + prediction)
    error = target - prediction
    for j in range(m):
        distance2 = 0.0
        for n in range(3):
            distance2 += (x[n] - c[a, j, n]) ** 2
        common = (error * factor) * w[a, j] * h[j]
        for n in range(3):
            new_c[j, n] = (c[a, j, n] + eta * (common * (x[n] - c[a, j, n]) / b[a, j] ** 2)
                           + momentum * (c[a, j, n] - old_c[a, j, n]))
        new_b[j] = (b[a, j] + eta * (common * distance2 / b[a, j] ** 3)
                    + momentum * (b[a, j] - old_b[a, j]))
    if gain_model:
        for j in range(m):
            h[j] *= factor  # the measurement row u h
    if kalman:
        # P- = P + q I; K = P- h / (h' P- h + r); Joseph form expanded for a scalar
        # measurement: (I - K h') P- (I - K h')' + r K K' = P- - K ph' - ph K' + (h'ph + r) K K'.
        for i in range(m):
            cov[a, i, i] += q
        innovation_variance = 0.0
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += cov[a, i, j] * h[j]
            ph[i] = acc
            innovation_variance += h[i] * acc
        innovation_variance += r
        for i in range(m):
            new_w[i] = w[a, i] + ph[i] / innovation_variance * error
        for i in range(m):
            for j in range(i + 1):
                gi, gj = ph[i] / innovation_variance, ph[j] / innovation_variance
                value = (cov[a, i, j] - gi * ph[j] - ph[i] * gj
                         + innovation_variance * gi * gj)
                cov[a, i, j] = value
                cov[a, j, i] = value
    else:
        for j in range(m):
            new_w[j] = w[a, j] + eta * error * h[j] + momentum * (w[a, j] - old_w[a, j])
    for j in range(m):
        for n in range(3):
            old_c[a, j, n] = c[a, j, n]
            c[a, j, n] = new_c[j, n]
        old_b[a, j] = b[a, j]
        b[a, j] = max(new_b[j], MIN_WIDTH)
        old_w[a, j] = w[a, j]
        w[a, j] = new_w[j]


@_jit()
def _network_output(a, x, c, b, w):
    """``W . h(x)`` of axis ``a`` (eq. 3-4)."""
    total = 0.0
    for j in range(b.shape[1]):
        total += w[a, j] * _activation(a, j, x, c, b)
    return total


@_jit()
def _command_sensitivity(a, x, c, b, w):
    """``d y_m / d u`` of axis ``a``: the first input's component of the input Jacobian."""
    total = 0.0
    for j in range(b.shape[1]):
        total += w[a, j] * _activation(a, j, x, c, b) / b[a, j] ** 2 * (c[a, j, 0] - x[0])
    return total


@_jit()
def _diverged(c, b, w, gains, max_abs_weight):
    """The adapter's divergence guard: a non-finite state or a weight above the limit."""
    for a in range(3):
        for j in range(b.shape[1]):
            if not (math.isfinite(w[a, j]) and abs(w[a, j]) <= max_abs_weight
                    and math.isfinite(b[a, j])):
                return True
            for n in range(3):
                if not math.isfinite(c[a, j, n]):
                    return True
    for g in range(3):
        for a in range(3):
            if not math.isfinite(gains[g, a]):
                return True
    return False


@_jit()
def _closed_loop(reference_pose, reference_velocity, dt, start, centres, widths, weights, gains0,
                 eta_gains, gain_low, gain_high, robot, noise_levels, sensor_noise, wheel_noise,
                 error_weights, filter_diagonals, settings, adaptation, adapt):
    """Weighted RMSE (eq. 11) and divergence resets of one robot over the reference, tuned online.

    ``noise_levels`` = (sensor sigma xy, sensor sigma theta, wheel sigma); ``sensor_noise``
    (steps + 1, 3) and ``wheel_noise`` (steps, 4) are the standard normals they scale;
    ``error_weights`` (steps,) weighs each step's squared error; ``adaptation`` is
    (feedforward correction, plant gain lo, hi, dead zone, leakage, increment penalty,
    lead rate, initial lead, lead lo, lead hi, noise scale, noise time constant, instrumental
    plant gain (1) or the network's (0), its time constant, normalised lead step (1) or the
    gradient (0), the lead's power time constant, bandwidth floor (1) or not (0)).
    """
    nominal_radius, true_radius, lever, delta, max_wheel, lag, slip = robot
    sigma_xy, sigma_theta, sigma_wheel = noise_levels[0], noise_levels[1], noise_levels[2]
    q_pose, r_pose = filter_diagonals[0], filter_diagonals[1]
    p0_weights, input_scale, max_abs_weight = settings[5], settings[6], settings[7]
    gain_model = settings[8] > 0.5
    correct = adaptation[0] > 0.5
    plant_lo, plant_hi, zone, leakage, penalty = (adaptation[1], adaptation[2], adaptation[3],
                                                  adaptation[4], adaptation[5])
    lead_rate, lead0, lead_lo, lead_hi = adaptation[6], adaptation[7], adaptation[8], adaptation[9]
    noise_scale, noise_blend = adaptation[10], min(dt / adaptation[11], 1.0)
    instrument, instrument_blend = adaptation[12] > 0.5, min(dt / adaptation[13], 1.0)
    lead_normalised, lead_blend, lead_power = adaptation[14] > 0.5, min(dt / adaptation[15],
                                                                        1.0), 0.0
    bandwidth_floor, reference_noise, reference_length = adaptation[16] > 0.5, 0.0, 0
    reference_previous, reference_before = np.zeros(2), np.zeros(2)
    moment_zv, moment_zu, steps_adapted = 0.0, 0.0, 0
    steps, m = reference_pose.shape[0] - 1, widths.shape[1]
    blend = 1.0 - math.exp(-dt / lag) if lag > 0.0 else 0.0
    pose = start.copy()
    pose[2] = _wrap(pose[2])
    sigma = np.array([sigma_xy, sigma_xy, sigma_theta])
    estimate = pose.copy()
    if sigma_xy > 0.0 or sigma_theta > 0.0:  # the filter starts from the first measurement
        for i in range(3):
            estimate[i] = pose[i] + sensor_noise[0, i] * sigma[i]
        estimate[2] = _wrap(estimate[2])
    variance = filter_diagonals[2].copy()
    wheel_state, wheels = np.zeros(4), np.zeros(4)
    integral, last_error, has_last = np.zeros(3), np.zeros(3), False
    error, derivative, candidate, command = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
    gains = gains0.copy()
    # The noise schedule: n, the previous filter correction (x, y), and (rho, rho^2, rho).
    noise_variance, has_correction = 0.0, False
    correction, previous_correction = np.zeros(2), np.zeros(2)
    schedule = np.ones(3)
    plant_gain, predicted_gain = np.ones(3), np.ones(3)
    lead, acceleration = np.full(3, lead0), np.zeros(3)
    lead_z, lead_w = np.zeros(3), np.zeros(3)
    c, b, w = centres.copy(), widths.copy(), weights.copy()
    old_c, old_b, old_w = c.copy(), b.copy(), w.copy()
    cov = np.zeros((3, m, m))
    for a in range(3):
        for j in range(m):
            cov[a, j, j] = p0_weights
    first = True
    prev_pose, prev_command, prev_velocity = np.zeros(3), np.zeros(3), np.zeros(3)
    prev_error, prev_integral, prev_derivative = np.zeros(3), np.zeros(3), np.zeros(3)
    tracking, velocity, measured = np.zeros(3), np.zeros(3), np.zeros(3)
    sensitivity, identified = np.zeros(3), np.zeros(3)
    x = np.zeros(3)
    network, memory = (c, b, w), (old_c, old_b, old_w)
    work = (np.zeros(m), np.zeros((m, 3)), np.zeros(m), np.zeros(m), np.zeros(m))
    squared, total_weight, resets = 0.0, 0.0, 0
    for k in range(steps):
        # Eq. 17 on the estimate with the lead on the reference acceleration, divided by the
        # plant gain, wheel limit by common scaling, conditional integration.
        for i in range(3):
            acceleration[i] = (reference_velocity[k, i] - reference_velocity[k - 1, i]) / dt \
                if k > 0 else 0.0
        for i in range(3):
            error[i] = estimate[i] - reference_pose[k, i]
        error[2] = _wrap(error[2])
        for i in range(3):
            derivative[i] = (error[i] - last_error[i]) / dt if has_last else 0.0
        if has_last:
            derivative[2] = _wrap(error[2] - last_error[2]) / dt
        for i in range(3):
            candidate[i] = integral[i] + error[i] * dt
        s, co = math.sin(delta + estimate[2]), math.cos(delta + estimate[2])
        saturated = False
        for attempt in range(2):
            for i in range(3):
                command[i] = (-schedule[0] * gains[0, i] * error[i]
                              - schedule[1] * gains[1, i] * candidate[i]
                              - schedule[2] * gains[2, i] * derivative[i]
                              + (reference_velocity[k, i] + lead[i] * acceleration[i])) \
                    / plant_gain[i]
            wheels[0] = (-s * command[0] + co * command[1] + lever * command[2]) / nominal_radius
            wheels[1] = (-co * command[0] - s * command[1] + lever * command[2]) / nominal_radius
            wheels[2] = (s * command[0] - co * command[1] + lever * command[2]) / nominal_radius
            wheels[3] = (co * command[0] + s * command[1] + lever * command[2]) / nominal_radius
            peak = max(abs(wheels[0]), abs(wheels[1]), abs(wheels[2]), abs(wheels[3]))
            scale = min(1.0, max_wheel / max(peak, 1e-300))
            for i in range(3):
                command[i] *= scale
            for i in range(4):
                wheels[i] *= scale
            if scale < 1.0:
                saturated = True
            if scale < 1.0 and attempt == 0:
                candidate[:] = integral  # saturated: the integral is not advanced
            else:
                break
        integral[:] = candidate
        last_error[:] = error
        has_last = True
        # Plant: wheel limit, first-order lag, process noise, eq. 14 integrated over dt.
        for i in range(4):
            # A non-finite command counts as zero (the robot stops rather than runs away).
            limited = min(max(wheels[i], -max_wheel), max_wheel) if math.isfinite(wheels[i]) \
                else 0.0
            wheel_state[i] = wheel_state[i] + blend * (limited - wheel_state[i]) if lag > 0.0 \
                else limited
        applied = np.empty(4)
        for i in range(4):
            noisy = wheel_state[i] + sigma_wheel * wheel_noise[k, i] if sigma_wheel > 0.0 \
                else wheel_state[i]
            applied[i] = min(max(noisy, -max_wheel), max_wheel)
        s, co = math.sin(delta + pose[2]) / 2.0, math.cos(delta + pose[2]) / 2.0
        l0, l1, l2, l3 = [true_radius * ((1.0 - slip) * applied[i]) for i in range(4)]
        velocity[0] = -s * l0 - co * l1 + s * l2 + co * l3
        velocity[1] = co * l0 - s * l1 - co * l2 + s * l3
        spin = 1.0 / (4.0 * lever)
        velocity[2] = spin * l0 + spin * l1 + spin * l2 + spin * l3
        for i in range(3):
            pose[i] += dt * velocity[i]
        pose[2] = _wrap(pose[2])
        # Pose Kalman filter, per axis (diagonal Q, R, P): predict with g_hat u(k), correct
        # with the measurement z(k+1).
        for i in range(3):
            estimate[i] += dt * (command[i] * plant_gain[i])
        estimate[2] = _wrap(estimate[2])
        for i in range(3):
            variance[i] += dt * q_pose[i]
            measurement = pose[i] + sensor_noise[k + 1, i] * sigma[i] \
                if (sigma_xy > 0.0 or sigma_theta > 0.0) else pose[i]
            if i == 2:
                measurement = _wrap(measurement)
            innovation = measurement - estimate[i]
            if i == 2:
                innovation = _wrap(innovation)
            gain = variance[i] / (variance[i] + r_pose[i])
            estimate[i] += gain * innovation
            variance[i] = (1.0 - gain) * variance[i] * (1.0 - gain) + gain * r_pose[i] * gain
        estimate[2] = _wrap(estimate[2])
        # Gain adapter on the new estimate, the applied command and s_r(k+1).
        for i in range(3):
            tracking[i] = reference_pose[k + 1, i] - estimate[i]
        tracking[2] = _wrap(tracking[2])
        if first:
            first = False
        else:
            if not saturated:  # the integral u(k) used
                for i in range(3):
                    prev_integral[i] = prev_integral[i] + prev_error[i] * dt
            for i in range(3):
                measured[i] = estimate[i] - prev_pose[i]
            measured[2] = _wrap(measured[2])
            for i in range(3):
                measured[i] /= dt
            for a in range(3):
                x[0] = command[a] / input_scale
                x[1] = prev_velocity[a] / input_scale
                x[2] = prev_command[a] / input_scale
                factor = x[0] if gain_model else 1.0
                _train_axis(a, x, measured[a] / input_scale, factor, network, memory, cov,
                            work, settings)
                if gain_model:
                    sensitivity[a] = max(1.0 + _network_output(a, x, c, b, w), 0.0) \
                        / plant_gain[a]
                    if correct:
                        x[1], x[2] = x[0], x[0]  # steady state: u(k) = u(k-1) = v(k-1)
                        identified[a] = 1.0 + _network_output(a, x, c, b, w)
                else:
                    sensitivity[a] = max(_command_sensitivity(a, x, c, b, w), 0.0)
            if adapt:
                predicted_gain[:] = plant_gain  # what u(k) was divided by, the filter used
                for a in range(3):
                    magnitude = max(abs(tracking[a]) - zone, 0.0)
                    zoned = magnitude if tracking[a] > 0.0 else -magnitude
                    if lead_rate > 0.0:
                        # The lead's sensitivity filter with the gains u(k) used, then its step.
                        lead_z[a] = lead_z[a] + dt * (
                            acceleration[a] - schedule[0] * gains[0, a] * lead_z[a]
                            - schedule[1] * gains[1, a] * lead_w[a])
                        lead_w[a] = lead_w[a] + dt * lead_z[a]
                        if not lead_normalised:
                            lead[a] = _clip(lead[a] + lead_rate * dt * zoned * lead_z[a],
                                            lead_lo, lead_hi)
                    drive = zoned * sensitivity[a] - penalty * (command[a] - prev_command[a])
                    regressors = (prev_error[a], prev_integral[a], prev_derivative[a])
                    for g in range(3):
                        value = (gains[g, a] + eta_gains[g] * (drive * regressors[g]) * schedule[g]
                                 - leakage * dt * (gains[g, a] - gains0[g, a]))
                        gains[g, a] = _clip(value, gain_low[g], gain_high[g])
                    if correct and not instrument:
                        plant_gain[a] = _clip(identified[a], plant_lo, plant_hi)
                if lead_rate > 0.0 and lead_normalised:
                    # One lead for the three axes, its step over the regressor's power.
                    drive, power = 0.0, 0.0
                    for i in range(2):
                        drive += tracking[i] * lead_z[i]
                        power += lead_z[i] * lead_z[i]
                    lead_power += lead_blend * (power - lead_power)
                    shared = _clip(lead[0] + lead_rate * dt * drive
                                   / (lead_power + MIN_LEAD_EXCITATION ** 2), lead_lo, lead_hi)
                    for i in range(3):
                        lead[i] = shared
                steps_adapted += 1
                # The adapter's second step has no previous period: not a regular sample.
                if correct and instrument and steps_adapted > 1:
                    # g = <z . v> / <z . u> over x and y, z the reference velocity of u(k).
                    zv, zu = 0.0, 0.0
                    for i in range(2):
                        zv += reference_velocity[k, i] * measured[i]
                        zu += reference_velocity[k, i] * command[i]
                    moment_zv += instrument_blend * (zv - moment_zv)
                    moment_zu += instrument_blend * (zu - moment_zu)
                    if moment_zu > MIN_EXCITATION:
                        shared = _clip(moment_zv / moment_zu, plant_lo, plant_hi)
                        for i in range(3):
                            plant_gain[i] = shared
                if noise_scale > 0.0:
                    # n: moving average of |c(k) - c(k-1)|^2 / 2 over x and y, c the correction.
                    for i in range(2):
                        correction[i] = dt * (measured[i] - predicted_gain[i] * command[i])
                    # A transient (saturated, or tracking error above the limit) and the step
                    # after it make no sample.
                    transient = saturated or math.hypot(tracking[0], tracking[1]) \
                        > NOISE_TRACKING_LIMIT
                    if has_correction and not transient:
                        sample = 0.25 * ((correction[0] - previous_correction[0]) ** 2
                                         + (correction[1] - previous_correction[1]) ** 2)
                        noise_variance += noise_blend * (sample - noise_variance)
                    previous_correction[:] = correction
                    has_correction = not transient
                    rho = 1.0 / (1.0 + noise_variance / noise_scale ** 2)
                    if bandwidth_floor:
                        # m: white noise of the reference velocity (second differences).
                        if steps_adapted > 1:
                            if reference_length >= 2 and not transient:
                                sample = 0.0
                                for i in range(2):
                                    second = (reference_velocity[k, i]
                                              - 2.0 * reference_previous[i] + reference_before[i])
                                    sample += second * second
                                reference_noise += noise_blend * (sample / 12.0 - reference_noise)
                            reference_length = min(reference_length + 1, 2)
                        else:
                            reference_length = 1
                        if transient:
                            reference_length = 0
                        for i in range(2):
                            reference_before[i] = reference_previous[i]
                            reference_previous[i] = reference_velocity[k, i]
                        floor = math.sqrt(reference_noise / max(noise_variance, MIN_NOISE)) \
                            / (0.5 * (gains[0, 0] + gains[0, 1]))
                        rho = min(max(rho, floor), 1.0)
                    schedule[0], schedule[1], schedule[2] = rho, rho * rho, rho
            if _diverged(c, b, w, gains, max_abs_weight):
                resets += 1
                c[:], b[:], w[:] = centres, widths, weights
                old_c[:], old_b[:], old_w[:] = centres, widths, weights
                cov[:] = 0.0
                for a in range(3):
                    for j in range(m):
                        cov[a, j, j] = p0_weights
                gains[:] = gains0
                plant_gain[:] = 1.0
                lead[:] = lead0
                lead_z[:] = 0.0
                lead_w[:] = 0.0
                lead_power = 0.0
            for i in range(3):
                prev_derivative[i] = (tracking[i] - prev_error[i]) / dt
            prev_derivative[2] = _wrap(tracking[2] - prev_error[2]) / dt
            prev_velocity[:] = measured
        prev_pose[:] = estimate
        prev_command[:] = command
        prev_error[:] = tracking
        # Eq. 11: position error and heading error times the lever arm, on the true pose.
        e0, e1 = pose[0] - reference_pose[k + 1, 0], pose[1] - reference_pose[k + 1, 1]
        e2 = _wrap(pose[2] - reference_pose[k + 1, 2]) * lever
        squared += error_weights[k] * (e0 * e0 + e1 * e1 + e2 * e2)
        total_weight += error_weights[k]
    return math.sqrt(squared / total_weight), resets


@_jit(parallel=True)
def _population(reference_pose, reference_velocity, dt, start, centres, widths, weights, gains,
                eta_gains, gain_low, gain_high, robots, noise_levels, sensor_noise, wheel_noise,
                error_weights, filter_diagonals, settings, adaptation, adapt):
    """Per individual (parallel) and member: the closed loop's RMSE and resets."""
    individuals, members = centres.shape[0], robots.shape[0]
    rmse = np.empty((individuals, members))
    resets = np.zeros((individuals, members), dtype=np.int64)
    for flat in prange(individuals * members):
        i, j = flat // members, flat % members
        r = robots[j]
        rmse[i, j], resets[i, j] = _closed_loop(
            reference_pose, reference_velocity, dt, start, centres[i], widths[i], weights[i],
            gains[i], eta_gains[i], gain_low, gain_high,
            (r[0], r[1], r[2], r[3], r[4], r[5], r[6]), noise_levels[j], sensor_noise[j],
            wheel_noise[j], error_weights, filter_diagonals, settings, adaptation[i], adapt)
    return rmse, resets


def fitness(parameters, members, configs, reference_pose, reference_velocity, noise,
            error_weights, adapt=True):
    """Weighted RMSE (eq. 11) of each individual on each member and its resets.

    Parameters
    ----------
    parameters : AdapterParameters
        Validated, batch shape ``(P,)``.
    members : sequence of TrainingScenario
        The scenario set (one trajectory, dt, duration and start pose; plants and noise
        differ).
    configs : sequence of RobotConfig
        Each member's robot (:meth:`TrainingScenario.robot_config`); every one must satisfy
        :func:`supports`, and they share the pose filter's settings.
    reference_pose, reference_velocity : numpy.ndarray, shape (steps + 1, 3)
        The trajectory sampled at ``k dt``.
    noise : sequence of NoiseTape
        Each member's standard normals (the same for every individual).
    error_weights : numpy.ndarray, shape (steps,)
        Weight of each step's squared error.
    adapt : bool
        False keeps the initial gains.

    Returns
    -------
    tuple of numpy.ndarray
        ``(rmse (P, members), resets (P, members))``.
    """
    if not all(supports(member, config) for member, config in zip(members, configs)):
        raise ValueError('the fused kernel needs numba and control on the estimate')
    p, training = parameters, parameters.training
    robots = np.array([(c.nominal_geometry.wheel_radius, c.plant.geometry.wheel_radius,
                        c.nominal_geometry.half_length, c.nominal_geometry.delta,
                        c.plant.max_wheel_speed, c.plant.motor_time_constant, c.plant.slip)
                       for c in configs], dtype=float)
    noise_levels = np.array([(c.sensor.sigma_xy, c.sensor.sigma_theta,
                              c.plant.wheel_speed_noise_std) for c in configs], dtype=float)
    config = configs[0]
    filter_diagonals = np.array([config.kf_process_noise_density, config.kf_measurement_variance,
                                 config.kf_initial_variance], dtype=float)
    settings = np.array([training.eta, training.momentum, training.kf_process_noise,
                         training.kf_measurement_noise, training.weight_training == 'kf',
                         training.kf_initial_variance, p.input_scale, p.max_abs_weight,
                         p.adaptation.identification == 'gain'])
    a = p.adaptation
    individuals = np.shape(p.kp)[0]
    adaptation = np.column_stack([np.broadcast_to(np.asarray(value, dtype=float), (individuals,))
                                  for value in (float(a.feedforward_correction),
                                                *a.plant_gain_bounds, a.dead_zone, a.leakage,
                                                a.increment_penalty, a.lead_rate,
                                                a.initial_lead, *a.lead_bounds, a.noise_scale,
                                                a.noise_time_constant,
                                                float(a.plant_gain_estimate == 'instrument'),
                                                a.plant_gain_time_constant,
                                                float(a.lead_step == 'normalised'),
                                                a.lead_time_constant,
                                                float(a.bandwidth_floor))])
    bounds = np.array([p.bounds[g] for g in ('kp', 'ki', 'kd')], dtype=float)

    def batch(array):
        return np.ascontiguousarray(array, dtype=float)
    return _population(batch(reference_pose), batch(reference_velocity), float(members[0].dt),
                       np.asarray(members[0].start_pose, dtype=float), batch(p.centres),
                       batch(p.widths), batch(p.weights),
                       batch(np.stack([p.kp, p.ki, p.kd], axis=-2)), batch(p.eta_gains),
                       bounds[:, 0].copy(), bounds[:, 1].copy(), robots, noise_levels,
                       batch([tape.sensor for tape in noise]),
                       batch([tape.wheels for tape in noise]), batch(error_weights),
                       filter_diagonals, settings, adaptation, bool(adapt))
