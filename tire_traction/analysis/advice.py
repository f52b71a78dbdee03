"""Slip advice: the slip of best tractive efficiency for a model, and what to tell the
operator when the tractor runs well above or below it.

* :func:`optimal_slip` -- the slip s* of maximum tractive efficiency TE(s) of any model with
  ``efficiency(s)`` (the wheel models of :mod:`tire_traction.model`; a tractor model with a
  tractor-level TE works the same way), by a grid over [0, ``hi``] (0.6) and a bounded Brent
  refinement around the best grid point: s* to 1e-6, TE(s*) to rounding.
* :func:`advise` -- (level, words) for an averaged current slip against s*, with the two
  margins ``advice.slip_high_margin_pct`` / ``advice.slip_low_margin_pct`` (percentage points
  of slip, default 5 each: the TE curve is flat at its top, so 5 points either side cost about
  0.01-0.03 of TE on the paper's soil; further out the loss grows quickly).
* :class:`SlipAdvisor` -- what the estimator core keeps for it: the mean slip and the share of
  working samples (drawbar force at or above the segmentation threshold) per diagnostics
  period, an exponential average of the working slip (``advice.averaging_s``), and at each
  report the ``/diagnostics`` status and the ``~/optimal_slip`` vector (x = s*, y = TE(s*),
  z = the model's TE at the averaged current slip).

Levels are those of ``diagnostic_msgs/DiagnosticStatus`` (OK 0, WARN 1, ERROR 2, STALE 3).
No ROS import.  See docs/identification.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np
from scipy import optimize

__all__ = ["SlipOptimum", "Advice", "optimal_slip", "advise", "SlipAdvisor", "LEVEL_OK",
           "LEVEL_WARN", "LEVEL_ERROR", "LEVEL_STALE", "SLIP_SEARCH_MAX"]

LEVEL_OK, LEVEL_WARN, LEVEL_ERROR, LEVEL_STALE = 0, 1, 2, 3

#: upper end of the slip search [-]: beyond 0.6 no tractor is worked on purpose
SLIP_SEARCH_MAX = 0.6
_GRID = 241                 # grid points over [0, SLIP_SEARCH_MAX]: 0.0025 apart
_XTOL = 1e-7                # Brent's absolute slip tolerance [-]


@dataclass(frozen=True)
class SlipOptimum:
    """The slip of best tractive efficiency of one model (SI: slip and TE as 0-1)."""

    slip: float                 #: s* [-]; NaN when not found
    efficiency: float           #: TE(s*) [-]; NaN when not found
    found: bool = True
    at_bound: bool = False      #: s* is the end of the search range (TE still rising)
    reason: str = ""            #: why not found


@dataclass(frozen=True)
class Advice:
    """One advice: diagnostics level and words, and the numbers behind them."""

    level: int
    message: str
    slip: float = math.nan          #: the averaged current slip compared [-]
    efficiency: float = math.nan    #: the model's TE at that slip [-]
    optimum: Optional[SlipOptimum] = None
    values: List[Tuple[str, str]] = field(default_factory=list)

    @property
    def vector(self) -> Tuple[float, float, float]:
        """``~/optimal_slip`` (geometry_msgs/Vector3Stamped): x = s*, y = TE(s*), z = the
        current TE (NaN when unknown: the core publishes nothing then)."""
        o = self.optimum
        if o is None or not o.found:
            return (math.nan, math.nan, self.efficiency)
        return (o.slip, o.efficiency, self.efficiency)


def optimal_slip(model, hi: float = SLIP_SEARCH_MAX, xtol: float = _XTOL) -> SlipOptimum:
    """The slip in [0, ``hi``] of maximum ``model.efficiency(s)`` [-].

    A grid of 241 points brackets the maximum; bounded Brent (``scipy.optimize.
    minimize_scalar``) refines it to ``xtol`` in slip.  Never raises: a model without pull
    anywhere in the range (TE = 0) or with non-finite TE gives ``found=False`` and a
    reason; a TE still rising at ``hi`` gives ``at_bound=True``.
    """
    if not (0.0 < hi <= 1.0):
        raise ValueError(f"hi must be in (0, 1], got {hi}")
    s = np.linspace(0.0, hi, _GRID)
    try:
        te = np.asarray(model.efficiency(s), dtype=float)
    except (ArithmeticError, ValueError) as exc:
        return SlipOptimum(math.nan, math.nan, False, False, f"efficiency failed: {exc}")
    if te.shape != s.shape or not np.all(np.isfinite(te)):
        return SlipOptimum(math.nan, math.nan, False, False,
                           "the model's tractive efficiency is not finite over 0..%g" % hi)
    k = int(np.argmax(te))
    if te[k] <= 0.0:
        return SlipOptimum(math.nan, math.nan, False, False,
                           f"no net pull at any slip up to {hi * 100:g} %")
    a, b = s[max(k - 1, 0)], s[min(k + 1, s.size - 1)]

    one = getattr(model, "predict_one", None)      # plain floats: ~1 us instead of ~10

    def neg(x):
        return -float(one(float(x))[1] if one is not None else model.efficiency(float(x)))
    r = optimize.minimize_scalar(neg, bounds=(a, b), method="bounded",
                                 options={"xatol": xtol})
    x, fx = float(r.x), -float(r.fun)
    if not (fx >= te[k]):           # Brent never returns worse than the grid's best
        x, fx = float(s[k]), float(te[k])
    return SlipOptimum(x, fx, True, at_bound=bool(k == s.size - 1 and hi - x <= 2 * xtol))


def _pct(x: float) -> str:
    return f"{x * 100:.0f} %"


def advise(slip: float, optimum: Optional[SlipOptimum], *, high_margin: float = 0.05,
           low_margin: float = 0.05, efficiency: float = math.nan,
           soil: str = "on this soil") -> Advice:
    """Words for an (averaged) current ``slip`` [-] against ``optimum``.

    WARN when ``slip > s* + high_margin`` ("reduce draft or add ballast": the wheels slip
    more than the efficient amount, power goes into the soil) or ``slip < s* - low_margin``
    ("the tractor could pull more at this slip: increase draft or remove ballast"), else OK.
    ``efficiency``: the model's TE at ``slip`` (quoted); ``soil``: how the soil is named
    ("on this soil" for identified values, "with the configured soil values" otherwise).
    """
    vals: List[Tuple[str, str]] = [("slip", f"{slip:.4f}"),
                                   ("efficiency", f"{efficiency:.4f}")]
    if optimum is None or not optimum.found:
        why = optimum.reason if optimum is not None else "no model"
        return Advice(LEVEL_WARN, f"no slip advice: {why}", slip, efficiency, optimum, vals)
    vals += [("optimal_slip", f"{optimum.slip:.4f}"),
             ("optimal_efficiency", f"{optimum.efficiency:.4f}"),
             ("high_margin", f"{high_margin:.4f}"), ("low_margin", f"{low_margin:.4f}")]
    te = (f" (TE {efficiency:.2f}, best {optimum.efficiency:.2f})"
          if math.isfinite(efficiency) else "")
    head = f"slip {_pct(slip)}, best {_pct(optimum.slip)} {soil}"
    if slip > optimum.slip + high_margin:
        return Advice(LEVEL_WARN, f"{head}: reduce draft or add ballast{te}", slip,
                      efficiency, optimum, vals + [("state", "above")])
    if slip < optimum.slip - low_margin:
        return Advice(LEVEL_WARN, f"{head}: increase draft or remove ballast{te}", slip,
                      efficiency, optimum, vals + [("state", "below")])
    return Advice(LEVEL_OK, f"{head}{te}", slip, efficiency, optimum,
                  vals + [("state", "near")])


class SlipAdvisor:
    """The slip advice of the live node (ROS-free).

    Per input set (hot path, a few additions each): :meth:`add_slip` with each valid slip,
    :meth:`add_force` with each measured drawbar force.  Per diagnostics period:
    :meth:`report` folds the period's mean slip into an exponential average (time constant
    ``averaging_s``; 0 = none) when the period was *working* (at least half of its force
    samples at or above ``force_threshold_n``: the plough in the ground; the average restarts
    after a headland turn), and returns the :class:`Advice` (its ``vector`` is
    ``~/optimal_slip``).
    """

    def __init__(self, high_margin: float = 0.05, low_margin: float = 0.05,
                 averaging_s: float = 10.0, force_threshold_n: float = 500.0):
        for name, v in (("high_margin", high_margin), ("low_margin", low_margin),
                        ("averaging_s", averaging_s)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        self.high_margin = float(high_margin)
        self.low_margin = float(low_margin)
        self.averaging_s = float(averaging_s)
        self.force_threshold_n = float(force_threshold_n)
        self._ns = 0
        self._ss = 0.0
        self._nf = 0
        self._nw = 0
        self._avg = math.nan
        self._last: Optional[float] = None

    @classmethod
    def from_settings(cls, settings, force_threshold_n: float = 500.0) -> "SlipAdvisor":
        """From :class:`tire_traction.config.AdviceSettings`."""
        return cls(settings.slip_high_margin, settings.slip_low_margin, settings.averaging_s,
                   force_threshold_n)

    def add_slip(self, slip: float) -> None:
        """One valid slip [-] (per input set)."""
        self._ns += 1
        self._ss += slip

    def add_force(self, force_n: float) -> None:
        """One measured drawbar force [N] (per input set)."""
        self._nf += 1
        if force_n >= self.force_threshold_n:
            self._nw += 1

    @property
    def slip(self) -> float:
        """The averaged working slip [-] (NaN until a working period)."""
        return self._avg

    def reset(self) -> None:
        """Forget the average (a clock jump, a new model)."""
        self._ns = self._nf = self._nw = 0
        self._ss = 0.0
        self._avg = math.nan
        self._last = None

    def report(self, now_s: float, optimum: Optional[SlipOptimum], model=None,
               soil: str = "on this soil") -> Advice:
        """The advice at steady time ``now_s`` [s]: fold the period, compare, reset the
        period counters.  ``model`` gives the current TE (``predict_one(s)[1]``)."""
        ns, ss, nf, nw = self._ns, self._ss, self._nf, self._nw
        self._ns = self._nf = self._nw = 0
        self._ss = 0.0
        return self.fold(now_s, ns, ss, nf, nw, optimum, model, soil)

    def fold(self, now_s: float, ns: int, ss: float, nf: int, nw: int,
             optimum: Optional[SlipOptimum], model=None, soil: str = "on this soil") -> Advice:
        """:meth:`report` with the period's counters given: ``ns`` valid slips summing to
        ``ss``, ``nf`` forces of which ``nw`` working; ``now_s`` [s] the period's time (the
        estimation core passes stamp time, so the advice is a function of the stamps)."""
        dt = (now_s - self._last) if self._last is not None else math.inf
        self._last = now_s
        working = nf > 0 and 2 * nw >= nf
        if ns == 0:
            self._avg = math.nan
            return Advice(LEVEL_STALE, "no valid slip in the last period", optimum=optimum)
        if not working:
            self._avg = math.nan
            return Advice(LEVEL_OK, f"not working (drawbar force below "
                          f"{self.force_threshold_n:g} N): no slip advice", ss / ns,
                          optimum=optimum, values=[("slip", f"{ss / ns:.4f}"),
                                                   ("state", "not working")])
        mean = ss / ns
        if math.isnan(self._avg) or self.averaging_s == 0.0:
            self._avg = mean
        else:
            alpha = 1.0 - math.exp(-max(dt, 0.0) / self.averaging_s)
            self._avg += alpha * (mean - self._avg)
        te = math.nan
        if model is not None:
            try:
                te = float(model.predict_one(self._avg)[1])
            except (ArithmeticError, ValueError):
                te = math.nan
        return advise(self._avg, optimum, high_margin=self.high_margin,
                      low_margin=self.low_margin, efficiency=te, soil=soil)
