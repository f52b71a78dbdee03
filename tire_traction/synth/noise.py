"""The noise of the synthetic runs: AR(1) (discretised Ornstein-Uhlenbeck) series, the one
implementation the plowing, soil, MFWD and field runs share."""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

__all__ = ["ar1_noise"]


def ar1_noise(rng: np.random.Generator, n: int, dt: float, tau: float,
              sigma: float) -> np.ndarray:
    """``n`` samples of AR(1) noise x[i] = a x[i-1] + e[i], a = exp(-dt/tau), with
    stationary standard deviation ``sigma`` (e[i] ~ N(0, sigma^2 (1 - a^2))), started in the
    stationary distribution (x[0] ~ N(0, sigma^2)).  ``dt`` the sample interval and ``tau``
    the correlation time [s].  Draws ``n`` normals for e, then one for x[0], from ``rng``."""
    if n == 0:
        return np.zeros(0)
    a = math.exp(-dt / tau)
    e = rng.standard_normal(n) * sigma * math.sqrt(1 - a * a)
    e[0] = rng.standard_normal() * sigma
    return signal.lfilter([1.0], [1.0, -a], e)
