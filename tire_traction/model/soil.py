"""Soil laws: pressure-sinkage (eq. 3), Mohr-Coulomb (eq. 12), Janosi-Hanamoto (eq. 13).

SI units: Pa, m, rad.

Equation numbers are those of Roşca et al., "Comparative analysis of some tire deformation
models used for the prediction of traction characteristics" (docs/model.md).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "pressure_sinkage",
    "mohr_coulomb",
    "janosi_hanamoto",
    "tau_max_fitted",
    "TAU_FIT_COEFFICIENT",
]


def pressure_sinkage(z, k: float, n: float, sinkage_scale: float = 100.0):
    """Normal pressure under a plate sunk ``z`` into the soil, eq. (3): p = k z^n.

    Parameters
    ----------
    z : sinkage [m] (negative values give 0: no contact).
    k : modulus [Pa / unit^n] where ``unit`` is the length unit k was measured in.
    n : exponent [-].
    sinkage_scale : [unit/m]; 100 when k is given per cm^n (the paper's table 3 value
        k = 55 kPa/cm^n, see docs/model.md "Units of k"), 1 for per m^n.

    Returns
    -------
    p : [Pa]
    """
    zz = np.maximum(np.asarray(z, dtype=float) * sinkage_scale, 0.0)
    return k * zz ** n


def mohr_coulomb(cohesion: float, pressure, friction_angle: float):
    """Soil shear strength, eq. (12): tau_max = c + p tan(gamma).

    cohesion c [Pa], normal pressure p [Pa], internal friction angle gamma [rad] -> [Pa].
    """
    return cohesion + np.asarray(pressure, dtype=float) * math.tan(friction_angle)


#: FITTED constant [kPa^(1 - 1/n)] of :func:`tau_max_fitted`: least-squares fit of
#: c + tan(gamma) * C * (G/A)^(1/n) to the three tau_max the paper prints (table 4: 53.3 kPa
#: at A = 0.145 m^2 and 52.01 kPa at A = 0.154 m^2; fig. 4: 49.635 kPa at A = 0.1739624 m^2;
#: G = 11.75 kN, c = 25 kPa, gamma = 32 deg, n = 1.3).  Residuals: +0.01, -0.05, +0.03 kPa.
#: Not physics: the paper gives no derivation of its tau_max, and eq. (12) with the mean
#: pressure G/A gives 75.5 / 72.7 kPa (docs/model.md "tau_max").
TAU_FIT_COEFFICIENT = 1.5425


def tau_max_fitted(cohesion: float, load: float, area: float, friction_angle: float,
                   n: float, coefficient: float = TAU_FIT_COEFFICIENT):
    """Maximum shear stress as the paper's program prints it -- a FITTED form.

    tau_max = c + tan(gamma) * C * (G/A [kPa])^(1/n)  [kPa], returned in Pa.

    cohesion [Pa], load G [N], area A [m^2], friction_angle gamma [rad], n [-].
    See :data:`TAU_FIT_COEFFICIENT` for what C was fitted to.
    """
    mean_pressure_kpa = load / area / 1e3
    p_eff_kpa = coefficient * mean_pressure_kpa ** (1.0 / n)
    return cohesion + p_eff_kpa * 1e3 * math.tan(friction_angle)


def janosi_hanamoto(tau_max, shear_displacement, shear_modulus: float):
    """Shear stress at shear displacement j, eq. (13): tau = tau_max (1 - exp(-j/K)).

    tau_max [Pa], j [m] (array), K [m] -> [Pa].
    """
    j = np.asarray(shear_displacement, dtype=float)
    with np.errstate(over="ignore"):     # j/K overflowing to inf is the limit tau -> tau_max
        return tau_max * -np.expm1(-j / shear_modulus)
