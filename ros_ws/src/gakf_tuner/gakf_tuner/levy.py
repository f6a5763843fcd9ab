"""Lévy flight by Mantegna's algorithm (paper eq. 10).

Pure core (numpy only).

``sigma_u = [Gamma(1 + beta) sin(pi beta / 2) / (Gamma((1 + beta) / 2) beta 2^((beta - 1) / 2))]^(1 / beta)``
and a step is ``u / |v|^(1 / beta)`` with ``u ~ N(0, sigma_u^2)``, ``v ~ N(0, 1)``.
The paper states ``1 < beta <= 3``; Mantegna's construction is a Lévy-stable
step only for ``0 < beta < 2`` (the paper's text, and DESIGN.md, use the
default 1.5), so 2 and above are refused.
"""

import math

import numpy as np


class LevyError(ValueError):
    """Raised for a beta outside (0, 2) (at 2, ``sin(pi) = 0`` gives ``sigma_u`` ~ 1e-8: the
    flight would never move)."""


def mantegna_sigma(beta):
    """``sigma_u`` of eq. 10 (0.6966 for ``beta = 1.5``)."""
    if not (math.isfinite(beta) and 0.0 < beta < 2.0):
        raise LevyError(f'beta must be in (0, 2), got {beta!r}')
    numerator = math.gamma(1.0 + beta) * math.sin(math.pi * beta / 2.0)
    denominator = math.gamma((1.0 + beta) / 2.0) * beta * 2.0 ** ((beta - 1.0) / 2.0)
    return (numerator / denominator) ** (1.0 / beta)


def levy_steps(rng, beta=1.5, size=None):
    """Draw Lévy-flight steps ``u / |v|^(1/beta)``.

    Parameters
    ----------
    rng : numpy.random.Generator
    beta : float
        Stability index in (0, 2).
    size : int or tuple, optional
        Output shape (a float when None).
    """
    sigma = mantegna_sigma(beta)
    u = rng.normal(0.0, sigma, size)
    v = rng.normal(0.0, 1.0, size)
    return u / np.abs(v) ** (1.0 / beta)
