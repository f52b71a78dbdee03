"""Schunn–Wallach goodness-of-fit measures between model points and data points.

The paper (table 5) scores the model with the measures of Schunn and Wallach (2005):
r², Pw95CI, MAD (eq. 17), RMSD (eq. 18) and MSAD (eq. 19); RMSSD (root mean squared
scaled deviation) is the fifth measure Schunn and Wallach define and is added here.

Notation: ``model`` m_i and ``data`` d_i are the model and data means of point i
(same unit, e.g. [N]); ``se`` is the standard error of each data mean, SE_i = s_i / √n_i
(same unit as the data); ``n`` is n_i, the number of values behind each data mean
(scalar or per point). All functions take array-likes and return floats.
"""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    'r2', 'pw95ci', 'mad', 'rmsd', 'msad', 'rmssd', 'ci95_halfwidth',
    'goodness_of_fit', 'GoodnessOfFit',
]


def _pair(model, data):
    m = np.asarray(model, dtype=float).ravel()
    d = np.asarray(data, dtype=float).ravel()
    if m.shape != d.shape:
        raise ValueError(f'model and data differ in length: {m.size} vs {d.size}')
    if m.size == 0:
        raise ValueError('no points to compare')
    return m, d


def _se(se, size):
    s = np.broadcast_to(np.asarray(se, dtype=float), (size,)).astype(float)
    if np.any(~(s > 0) | ~np.isfinite(s)):
        raise ValueError('standard errors must be positive and finite')
    return s


def ci95_halfwidth(se, n):
    """Half-width of the 95 % confidence interval of a data mean [unit of se].

    t(0.975, n_i − 1) · SE_i, Student's t with n_i − 1 degrees of freedom
    (t(0.975, 8) = 2.306 for the paper's n_i = 9).
    """
    se = np.asarray(se, dtype=float)
    n = np.asarray(n, dtype=float)
    if np.any(n < 2):
        raise ValueError('n_i must be at least 2 for a confidence interval')
    from scipy import stats     # lazy: ~1 s of import, only where a CI is computed (CLI start-up)
    return stats.t.ppf(0.975, n - 1.0) * se


def r2(model, data):
    """Squared Pearson correlation coefficient r² between model and data [-].

    Schunn and Wallach's measure of how well the model follows the trend of the data
    (the paper's "Pearson correlation coefficient r²", table 5). NaN if either series
    is constant.
    """
    m, d = _pair(model, data)
    if m.size < 2 or np.ptp(m) == 0 or np.ptp(d) == 0:
        return math.nan
    r = np.corrcoef(m, d)[0, 1]
    return float(r * r)


def pw95ci(model, data, se, n):
    """Percentage of model points within the 95 % confidence interval of the data [%].

    Pw95CI = 100 · #{i : |m_i − d_i| ≤ t(0.975, n_i − 1) · SE_i} / n (table 5).
    """
    m, d = _pair(model, data)
    s = _se(se, m.size)
    half = np.broadcast_to(ci95_halfwidth(s, n), (m.size,))
    return float(100.0 * np.count_nonzero(np.abs(m - d) <= half) / m.size)


def mad(model, data):
    """Mean absolute deviation, eq. (17) [unit of data].

    MAD = Σ |m_i − d_i| / n
    """
    m, d = _pair(model, data)
    return float(np.mean(np.abs(m - d)))


def rmsd(model, data):
    """Root mean squared deviation, eq. (18) [unit of data].

    RMSD = √( Σ (m_i − d_i)² / n )
    """
    m, d = _pair(model, data)
    return float(np.sqrt(np.mean((m - d) ** 2)))


def msad(model, data, se):
    """Mean scaled absolute deviation, eq. (19) [-].

    MSAD = Σ |m_i − d_i| · √n_i / (n · s_i) = mean(|m_i − d_i| / SE_i), SE_i = s_i / √n_i.
    1.5 means the model is on average 1.5 standard errors off the data.
    """
    m, d = _pair(model, data)
    s = _se(se, m.size)
    return float(np.mean(np.abs(m - d) / s))


def rmssd(model, data, se):
    """Root mean squared scaled deviation (Schunn and Wallach) [-].

    RMSSD = √( Σ ((m_i − d_i) / SE_i)² / n ), SE_i = s_i / √n_i.
    """
    m, d = _pair(model, data)
    s = _se(se, m.size)
    return float(np.sqrt(np.mean(((m - d) / s) ** 2)))


@dataclass(frozen=True)
class GoodnessOfFit:
    """The Schunn-Wallach measures of one model against one set of data points.

    ``mad`` and ``rmsd`` are in the unit of the data (N for forces); the others are
    dimensionless (``pw95ci_percent`` in %).  A measure that is undefined for these data is
    NaN and ``undefined`` says why (e.g. ``{'msad': 'standard error 0 at point 3'}``): r² of
    a constant series, the SE-scaled measures where a standard error is zero or not finite.
    """

    r2: float
    pw95ci_percent: float
    mad: float
    rmsd: float
    msad: float
    rmssd: float
    points: int
    undefined: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def as_json(self, unit: str = "") -> dict:
        """The JSON form (docs/json.md): the measures, ``points`` and ``undefined``, with the
        unit of the data in the keys of the two measures that carry it: ``unit="n"`` gives
        ``mad_n`` and ``rmsd_n`` (forces in N), ``""`` gives ``mad`` and ``rmsd`` (ratios
        such as the efficiency)."""
        tail = f"_{unit}" if unit else ""
        return {"r2": self.r2, "pw95ci_percent": self.pw95ci_percent,
                f"mad{tail}": self.mad, f"rmsd{tail}": self.rmsd, "msad": self.msad,
                "rmssd": self.rmssd, "points": self.points, "undefined": dict(self.undefined)}


def goodness_of_fit(model, data, se, n) -> GoodnessOfFit:
    """All measures at once (:class:`GoodnessOfFit`); never raises for degenerate data.

    Parameters
    ----------
    model, data : array
        Model and data means m_i, d_i [unit].
    se : array or float
        Standard errors SE_i of the data means [unit].
    n : array or int
        n_i, values behind each data mean.

    Returns
    -------
    GoodnessOfFit
        Undefined measures are NaN, with the reason in ``undefined``: r² when either series
        is constant; Pw95CI, MSAD and RMSSD when a standard error is zero, negative or not
        finite (a steady run whose windows all read the same force).

    References
    ----------
    Schunn, C. D., Wallach, D. (2005); the paper's eqs. (17)-(19) and table 5.
    """
    m, d = _pair(model, data)
    undefined = {}
    r = r2(m, d)
    if not math.isfinite(r):
        undefined["r2"] = "a constant series has no correlation"
    s = np.broadcast_to(np.asarray(se, dtype=float), (m.size,)).astype(float)
    bad = np.flatnonzero(~(s > 0) | ~np.isfinite(s))
    if bad.size:
        why = (f"standard error {s[bad[0]]:g} at point {bad[0] + 1} "
               f"({bad.size} of {m.size} points): the scaled measures need SE > 0")
        pw = ms = rs = math.nan
        undefined.update(pw95ci_percent=why, msad=why, rmssd=why)
    else:
        pw = pw95ci(m, d, s, n)
        ms = msad(m, d, s)
        rs = rmssd(m, d, s)
    return GoodnessOfFit(r2=r, pw95ci_percent=pw, mad=mad(m, d), rmsd=rmsd(m, d), msad=ms,
                         rmssd=rs, points=int(m.size), undefined=undefined)
