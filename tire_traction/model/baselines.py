"""Empirical traction baselines: Brixius (1987) as in ASAE D497, and Wismer & Luth (1974).

They are scored next to the semi-empirical model.

The paper's introduction names them as the empirical models its semi-empirical model
competes with (Wismer and Luth's soil-tyre numeric for bias tyres; Brixius's refinement of
it, "gross traction ratio as a function of slip and wheel mobility number").  Both are
cone-index models: the only soil property they use is the cone index CI
(``soil.cone_index_kpa``); the bevameter parameters (k, n, c, phi, K) have no influence.

Both classes have exactly the interface of
:class:`tire_traction.model.traction.TractionModel` (``name``, ``kind``, ``family``, ``si``,
``gross_traction``, ``rolling_resistance``, ``net_traction``, ``efficiency``, ``predict``,
``predict_one``, ``forces_one``, ``curve``, ``with_parameters``, ``at_load``,
``wheel_numeric``) except that there is no contact patch: ``contact`` is ``None``.  SI units
(N, Pa, m), slip as a 0-1 ratio; a scalar slip gives a float, an array gives an array of the
same shape; NaN slip gives NaN (:mod:`tire_traction.model.curves`).

Parameters used (paper-unit names of :mod:`tire_traction.config.parameters`):

====================  ==========================  =====================================
symbol                parameter                   used by
====================  ==========================  =====================================
CI                    ``soil.cone_index_kpa``     both numerics
W (= G)               ``tyre.load_kn``            both numerics, all force ratios
d                     ``tyre.outer_diameter_m``   both numerics
b                     ``tyre.section_width_m``    both numerics (or ``tyre.contact_width_m``
                                                  when ``model.bn_width = contact``, the same
                                                  width the semi-empirical model's Bn uses)
h                     ``tyre.section_height_m``   Brixius Bn
delta (= z_p)         ``tyre.deflection_m``       Brixius Bn
====================  ==========================  =====================================

Sources and what was verified (docs/beyond.md "Sources"):

* **Brixius** -- Brixius, W. W. (1987), *Traction prediction equations for bias ply tires*,
  ASAE Paper 87-1622, St. Joseph, MI; reproduced in ASAE D497.4 and later editions
  (*Agricultural Machinery Management Data*; the paper cites D497.7).  The wheel numeric is
  the paper's eq. (15) and the motion resistance ratio its eq. (14), so these two agree with
  the paper by construction.  The gross traction coefficients (0.88, 0.1, 7.5, 0.04) were
  corroborated by secondary code (a tillage decision-support package whose docstring gives
  the same equation and calls 7.5 "the standard Wismer-Luth/Brixius literature value"); the
  D497.7 text itself was not reachable.  The standard's *radial-tyre* variant (a different
  set of coefficients) was not found, so only the bias-ply equations are implemented -- the
  U-650's 14.00-38 is a bias-ply tyre, which is the case they were fitted for.
* **Wismer & Luth** -- Wismer, R. D., Luth, H. J. (1974), *Off-road traction prediction for
  wheeled vehicles*, Transactions of the ASAE 17(1): 8-10 (also J. Terramechanics 10(2):
  49-61, 1973; the paper cites the 1972 ASAE meeting paper).  Bias tyres, cohesive-frictional
  soils.  The coefficients (0.75, 0.3, 1.2, 0.04) were corroborated by two independent
  implementations (a Webots tractor physics plugin and a Python tool); the original text was
  not reached.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from .curves import TractionCurve, clip_slip, like_input, traction_efficiency
from .inputs import SIParameters
from .rolling import D497_BIAS_PLY, rolling_resistance_terms, wheel_numeric

__all__ = ["BrixiusModel", "WismerLuthModel", "WismerLuthCoefficients", "WISMER_LUTH"]


@dataclass(frozen=True)
class WismerLuthCoefficients:
    """Wismer & Luth (1974) coefficients.

    torque (gross traction) ratio GT/W = gt_max (1 - exp(-gt_cn Cn s));
    rolling resistance ratio (towed wheel) RR/W = rr_cn / Cn + rr_offset;
    pull ratio P/W = GT/W - RR/W.
    """

    gt_max: float = 0.75
    gt_cn: float = 0.3
    rr_cn: float = 1.2
    rr_offset: float = 0.04


#: The one Wismer & Luth coefficient set (see the module docstring for its sources).
WISMER_LUTH = WismerLuthCoefficients()


class _CIModel:
    """Shared machinery of the cone-index models: ratios -> forces, efficiency, curve."""

    name = ""
    family = "baseline"
    contact = None           # no contact patch: these models do not solve one

    def __init__(self, si: SIParameters, deformation: str | None = None):
        self.si = si
        self.kind = self.name
        self.load = si.load
        self.wheel_numeric = self._numeric(si)

    def with_parameters(self, si: SIParameters):
        """The same model kind for another parameter set (no solve: microseconds)."""
        return type(self)(si)

    def at_load(self, load: float):
        """The model with the wheel load W = ``load`` [N]."""
        return self.with_parameters(self.si.replace(load=float(load)))

    # ratios, subclasses -------------------------------------------------------------
    def _numeric(self, si: SIParameters) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _gt_ratio(self, s):  # pragma: no cover - abstract
        raise NotImplementedError

    def _rr_ratio(self, s):  # pragma: no cover - abstract
        raise NotImplementedError

    # forces --------------------------------------------------------------------------
    def gross_traction(self, slip):
        """Gross traction GT = W (GT/W)(s) [N]."""
        s = clip_slip(slip)
        return like_input(self.load * self._gt_ratio(s), slip)

    def rolling_resistance(self, slip):
        """Motion (rolling) resistance MR = W (MR/W)(s) [N]."""
        s = clip_slip(slip)
        return like_input(self.load * self._rr_ratio(s), slip)

    def net_traction(self, slip):
        """Net traction NT = GT - MR (ASAE S296) [N]."""
        s = clip_slip(slip)
        return like_input(self.load * (self._gt_ratio(s) - self._rr_ratio(s)), slip)

    def efficiency(self, slip):
        """Tractive efficiency TE = (NT/GT)(1 - s) (ASAE D497; the paper's eq. 16) [-].

        0 where GT <= MR (no net pull: nothing is delivered), as in TractionModel.
        """
        s = clip_slip(slip)
        gt = self._gt_ratio(s)
        rr = self._rr_ratio(s)
        return like_input(traction_efficiency(s, gt, gt - rr), slip)

    def predict(self, slip):
        """(net traction [N], efficiency [-]), as :meth:`TractionModel.predict`."""
        return self.net_traction(slip), self.efficiency(slip)

    def predict_one(self, slip: float) -> tuple[float, float]:
        """:meth:`predict` for one float slip, in plain floats."""
        s = float(slip)
        return float(self.net_traction(s)), float(self.efficiency(s))

    def forces_one(self, slip: float) -> tuple[float, float]:
        """Gross traction and rolling resistance [N] for one float slip.

        (gross traction [N], rolling resistance [N]) for one float slip (clipped; NaN
        gives NaN), on Python floats (the tractor's per-message path: ~0.7 us instead of
        ~14 us through the array methods; the same ratio methods, so the same equations).
        """
        s = float(slip)
        if s != s:
            return math.nan, math.nan
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        return float(self.load * self._gt_ratio(s)), float(self.load * self._rr_ratio(s))

    def curve(self, slip) -> TractionCurve:
        """All quantities over an array of slip (forces [N])."""
        s = clip_slip(slip)
        gt = self._gt_ratio(s)
        rr = np.broadcast_to(self._rr_ratio(s), s.shape).astype(float)
        return TractionCurve(s, self.load * gt, self.load * rr, self.load * (gt - rr),
                             traction_efficiency(s, gt, gt - rr))

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name}: numeric={self.wheel_numeric:.2f})"


class BrixiusModel(_CIModel):
    """Brixius (1987) bias-ply traction equations (ASAE D497).

    Brixius (1987) bias-ply traction equations as in ASAE D497.4+ (coefficients
    :data:`tire_traction.model.rolling.D497_BIAS_PLY`).

    * wheel (mobility) numeric, the paper's eq. (15):
      Bn = (CI b d / W) (1 + 5 delta/h) / (1 + 3 b/d)
    * gross traction ratio: GT/W = 0.88 (1 - e^(-0.1 Bn)) (1 - e^(-7.5 s)) + 0.04
    * motion resistance ratio, the paper's eq. (14): MR/W = 1/Bn + 0.04 + 0.5 s / sqrt(Bn)
    * net traction NT = GT - MR; tractive efficiency TE = (NT/GT)(1 - s) (eq. 16)

    ``wheel_numeric`` is Bn (identical to the semi-empirical model's Bn for the same
    parameters, so the two models share their rolling resistance exactly).
    """

    name = "brixius"

    def _numeric(self, si):
        return wheel_numeric(si.cone_index, si.bn_width_m, 2 * si.r0, si.load,
                             si.deflection, si.section_height)

    def _gt_ratio(self, s):
        c = D497_BIAS_PLY
        return (c.gt_max * (1.0 - math.exp(-c.gt_bn * self.wheel_numeric))
                * -np.expm1(-c.gt_slip * s) + c.gt_offset)

    def _rr_ratio(self, s):
        a, b = rolling_resistance_terms(self.wheel_numeric)
        return a + b * s


class WismerLuthModel(_CIModel):
    """Wismer & Luth (1974) traction equations for bias tyres.

    Wismer & Luth (1974) traction equations for bias tyres (coefficients
    :data:`WISMER_LUTH`).

    * wheel (soil-tyre) numeric: Cn = CI b d / W
    * gross traction (torque) ratio: GT/W = 0.75 (1 - e^(-0.3 Cn s))
    * rolling resistance ratio (towed-wheel value, slip-independent): RR/W = 1.2/Cn + 0.04
    * pull ratio: NT/W = 0.75 (1 - e^(-0.3 Cn s)) - (1.2/Cn + 0.04)
    * tractive efficiency TE = (NT/GT)(1 - s), the same definition as eq. (16)

    ``wheel_numeric`` is Cn (no deflection or aspect-ratio terms: Bn = Cn (1 + 5 delta/h) /
    (1 + 3 b/d) is Brixius's refinement of it).
    """

    name = "wismer_luth"

    def _numeric(self, si):
        c = WISMER_LUTH
        try:
            cn = si.cone_index * si.bn_width_m * (2 * si.r0) / si.load
            # the rolling resistance W (rr_cn / Cn + rr_offset) must be finite too (a Cn so
            # small that it overflows, as for the Brixius Bn of eq. 15)
            ok = math.isfinite(cn) and cn > 0.0 and math.isfinite(
                si.load * (c.rr_cn / cn + c.rr_offset))
        except (ZeroDivisionError, OverflowError):
            cn, ok = math.nan, False
        if not ok:
            raise ModelError(f"wheel numeric Cn = {cn:g} is not a positive finite number with "
                             "a finite rolling resistance: check soil.cone_index_kpa, "
                             "tyre.section_width_m, tyre.load_kn", "soil.cone_index_kpa")
        return cn

    def _gt_ratio(self, s):
        c = WISMER_LUTH
        return c.gt_max * -np.expm1(-c.gt_cn * self.wheel_numeric * s)

    def _rr_ratio(self, s):
        c = WISMER_LUTH
        # slip-independent, but NaN slip stays NaN (the slip rule of model.curves); s is
        # clipped to [0, 1], so 0 * s is 0 or NaN
        return s * 0.0 + (c.rr_cn / self.wheel_numeric + c.rr_offset)
