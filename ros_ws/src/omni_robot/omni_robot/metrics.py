"""Tracking metrics shared by the offline simulator, the run script and the report.

Pure core (numpy only).
"""

import numpy as np

#: Position error below which a robot counts as settled (m).
SETTLING_THRESHOLD_M = 0.05


def position_error(pose, reference_pose):
    """Euclidean position error ``|p - p_r|`` per sample.

    Parameters
    ----------
    pose, reference_pose : array_like, shape (n, ..., >=2)

    Returns
    -------
    numpy.ndarray, shape (n, ...)
    """
    diff = np.asarray(pose, dtype=float)[..., :2] - np.asarray(reference_pose, dtype=float)[..., :2]
    return np.hypot(diff[..., 0], diff[..., 1])


def settling_time(time, error, threshold=SETTLING_THRESHOLD_M):
    """First time after which ``error`` stays below ``threshold``.

    Parameters
    ----------
    time : array_like, shape (n,)
    error : array_like, shape (n,)
    threshold : float

    Returns
    -------
    float or None
        The settling time in s, or None when the error is above the threshold
        at the last sample (never settled) or there are no samples.
    """
    time = np.asarray(time, dtype=float)
    above = np.flatnonzero(np.asarray(error, dtype=float) >= threshold)
    if time.size == 0 or (above.size and above[-1] == time.size - 1):
        return None
    if above.size == 0:
        return float(time[0])
    return float(time[above[-1] + 1])


def error_summary(time, error, steady_from=10.0, threshold=SETTLING_THRESHOLD_M):
    """Settling time, RMS and max of ``error`` (RMS and max over ``t >= steady_from``).

    Returns
    -------
    dict
        ``{"settling_time_s", "rms_m", "max_m"}``; RMS/max are None with no sample
        in the steady window.
    """
    time = np.asarray(time, dtype=float)
    error = np.asarray(error, dtype=float)
    steady = error[time >= steady_from]
    return {
        'settling_time_s': settling_time(time, error, threshold),
        'rms_m': float(np.sqrt(np.mean(steady ** 2))) if steady.size else None,
        'max_m': float(np.max(steady)) if steady.size else None,
    }
