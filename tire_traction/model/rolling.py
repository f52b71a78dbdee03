"""Rolling resistance: the wheel numeric Bn (eq. 15) and the motion resistance (eq. 14).

The Brixius (1987) coefficients of ASAE D497 are in one place here.  SI units: N, Pa, m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError

__all__ = ["BrixiusCoefficients", "D497_BIAS_PLY", "wheel_numeric", "rolling_resistance",
           "rolling_resistance_terms"]


@dataclass(frozen=True)
class BrixiusCoefficients:
    """The Brixius (1987) bias-ply traction equations' coefficients, as in ASAE D497.

    GT/W = gt_max (1 - exp(-gt_bn Bn)) (1 - exp(-gt_slip s)) + gt_offset
    MR/W = mr_bn / Bn + mr_offset + mr_slip s / sqrt(Bn)          (the paper's eq. 14)
    Bn = (CI b d / W) (1 + bn_deflection delta/h) / (1 + bn_aspect b/d)   (eq. 15)
    """

    gt_max: float = 0.88
    gt_bn: float = 0.1
    gt_slip: float = 7.5
    gt_offset: float = 0.04
    mr_bn: float = 1.0
    mr_offset: float = 0.04
    mr_slip: float = 0.5
    bn_deflection: float = 5.0
    bn_aspect: float = 3.0


#: The one published coefficient set used by eq. (14), eq. (15), the semi-empirical model's
#: rolling resistance and the Brixius baseline: Brixius, W. W. (1987), *Traction prediction
#: equations for bias ply tires*, ASAE Paper 87-1622, reproduced in ASAE D497.4 and later
#: (docs/beyond.md "Sources").
D497_BIAS_PLY = BrixiusCoefficients()


def wheel_numeric(cone_index: float, width: float, diameter: float, load: float,
                  deflection: float, section_height: float,
                  coefficients: BrixiusCoefficients = D497_BIAS_PLY) -> float:
    """Wheel (mobility) numeric Bn of ASAE D497 (Brixius 1987), eq. (15).

    Bn = (CI b d / G) (1 + 5 delta/h) / (1 + 3 b/d)

    Parameters
    ----------
    cone_index : float
        Cone index CI [Pa].
    width : float
        Tyre width b [m] (which width: docs/model.md "Bn's width").
    diameter : float
        Unloaded diameter d = 2 r0 [m].
    load : float
        Wheel load G [N].
    deflection : float
        Tyre deflection delta = z_p [m].
    section_height : float
        Section height h [m].
    coefficients : BrixiusCoefficients
        Defaults to :data:`D497_BIAS_PLY`.

    Returns
    -------
    Bn : float
        [-]

    Raises
    ------
    ModelError
        When Bn is not a positive finite number for which eq. (14) gives a finite R_r, e.g.
        a cone index or width so small that Bn underflows to 0, or so large it overflows.

    References
    ----------
    The paper's eq. (15); ASAE D497.
    """
    c = coefficients
    try:
        bn = (cone_index * width * diameter / load) * (
            1.0 + c.bn_deflection * deflection / section_height) / (
            1.0 + c.bn_aspect * width / diameter)
        # eq. (14) at s = 1 (its largest value) must be finite too
        ok = math.isfinite(bn) and bn > 0.0 and math.isfinite(
            load * sum(rolling_resistance_terms(bn, c)))
    except (ZeroDivisionError, OverflowError):
        bn, ok = math.nan, False
    if not ok:
        raise ModelError(
            f"wheel numeric Bn = {bn:g} (eq. 15) gives no finite rolling resistance (eq. 14): "
            "check soil.cone_index_kpa, tyre.section_width_m / tyre.contact_width_m "
            "(model.bn_width), tyre.outer_diameter_m, tyre.load_kn", "soil.cone_index_kpa")
    return bn


def rolling_resistance_terms(bn: float, coefficients: BrixiusCoefficients = D497_BIAS_PLY
                             ) -> tuple[float, float]:
    """(a, b) of eq. (14) written as R_r / G = a + b s [-].

    a = 1/Bn + 0.04, b = 0.5 / sqrt(Bn) for the default coefficients.
    """
    c = coefficients
    return c.mr_bn / bn + c.mr_offset, c.mr_slip / math.sqrt(bn)


def rolling_resistance(load: float, bn: float, slip,
                       coefficients: BrixiusCoefficients = D497_BIAS_PLY):
    """Rolling (motion) resistance, eq. (14): R_r = G (1/Bn + 0.04 + 0.5 s / sqrt(Bn)).

    Parameters
    ----------
    load : float
        Wheel load G [N].
    bn : float
        Wheel numeric Bn [-] (:func:`wheel_numeric`).
    slip : float or array
        Slip s [-] (0..1).

    Returns
    -------
    R_r : float or array
        [N], the shape of ``slip``.

    References
    ----------
    The paper's eq. (14); ASAE D497 (Brixius 1987).
    """
    a, b = rolling_resistance_terms(bn, coefficients)
    s = np.asarray(slip, dtype=float)
    return load * (a + b * s)
