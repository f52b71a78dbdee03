"""What every traction model shares: slip handling, eq. (16) and the slip-sweep record.

Slip rules, for every model of :mod:`tire_traction.model`: slip is clipped to [0, 1]
(inf -> 1, -inf -> 0); NaN slip gives NaN (NaN in -> NaN out, never a number made up for it);
a scalar slip gives a float, an array an array of the same shape.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TractionCurve", "traction_efficiency", "clip_slip", "like_input"]


@dataclass(frozen=True)
class TractionCurve:
    """A slip sweep: arrays of equal length.

    Attributes
    ----------
    slip : ndarray
        [-], 0..1.
    gross_traction, rolling_resistance, net_traction : ndarray
        [N].
    efficiency : ndarray
        Traction efficiency [-] (eq. 16).
    """

    slip: np.ndarray
    gross_traction: np.ndarray
    rolling_resistance: np.ndarray
    net_traction: np.ndarray
    efficiency: np.ndarray


def traction_efficiency(slip, gross, net):
    """Traction efficiency, eq. (16): eta = (1 - s)(1 - R_r/F_t) = (1 - s) F_N / F_t.

    Parameters
    ----------
    slip : array
        Slip s [-].
    gross : array
        Gross traction F_t (any force unit, or a ratio to the load).
    net : array
        Net traction F_N = F_t - R_r (same unit as ``gross``).

    Returns
    -------
    eta : ndarray
        [-]; 0 where F_N <= 0 (no net pull: nothing is delivered), including s = 0; NaN
        stays NaN.  A new array; the inputs are not modified.

    References
    ----------
    The paper's eq. (16); ASAE D497 (TE = (NT/GT)(1 - s)).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        eta = np.divide(net, gross)
    eta *= 1.0 - slip
    np.putmask(eta, net <= 0.0, 0.0)
    return eta


def clip_slip(slip) -> np.ndarray:
    """Slip as a float array clipped to [0, 1].

    Slip as a float array (at least 1-d, so in-place ufuncs work) clipped to [0, 1]; NaN
    stays NaN.
    """
    return np.clip(np.atleast_1d(np.asarray(slip, dtype=float)), 0.0, 1.0)


def like_input(value, like):
    """A float for a scalar ``like``, else ``value`` (the array)."""
    return float(np.asarray(value).reshape(-1)[0]) if np.ndim(like) == 0 else value
