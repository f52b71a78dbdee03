"""Tyre-soil contact geometry: eqs. (1), (2), (4)-(11) of the paper.  SI units.

The wheel of unloaded radius r0 is replaced by an arc of radius r_d > r0 (the flattened
tyre) and centre half-angle beta; the undeformed circle cuts the soil surface at half-angle
alpha.  With the deflection z_p given (eqs. 10 and 11 are one equation, so z_p must be an
input -- docs/model.md "Which quantities are inputs"), alpha is the one unknown:

* eq. (1):  l_c = 2 r_d sin(beta) = 2 r0 sin(alpha)
* eq. (11): z_p = r0 (1 - cos alpha) - r_d (1 - cos beta)
  => tan(beta/2) = (r0 (1 - cos alpha) - z_p) / (r0 sin alpha), r_d = r0 sin(alpha)/sin(beta)
* eq. (10): z_c = r0 - z_p - r0 cos(alpha)           (sinkage, = r_d (1 - cos beta))
* eq. (4):  soil reaction  k ∫_0^{2 beta} b(phi) r_d^{n+1} [cos(beta-phi) - cos beta]^n
            cos(beta-phi) dphi  =  q_p ΔV_p                             (eqs. 5 and 9)
* eq. (2):  the patch is a super ellipse; its width at x from the centre is
            b(x) = l_w (1 - |2x/l_c|^k)^(1/k), x = r_d sin(phi - beta)
* eq. (7):  elliptic model: l_w = sqrt(b^2 + 2 h z_p - z_p^2); constant model: l_w = b
* eq. (8):  elliptic ΔV_p = pi/2 [alpha r0 b h - beta r_d l_w (h - z_p)]
* constant ΔV_p: see :func:`volume_change_constant` (eq. 5 as printed has no solution
  near table 4; the default is the constant-section analogue of eq. 8).

:func:`solve_contact` finds alpha by bracketing and Brent's method.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from ..errors import ModelError
from .inputs import SIParameters
from .soil import mohr_coulomb, pressure_sinkage, tau_max_fitted

__all__ = [
    "ContactSolution",
    "super_ellipse_area",
    "super_ellipse_width",
    "loaded_width_elliptic",
    "arc_geometry",
    "soil_reaction",
    "volume_change_elliptic",
    "volume_change_constant",
    "solve_contact",
    "shear_strength",
    "geometry_changes",
    "GEOMETRY_FIELDS",
    "pressure_distribution",
]

_GL_NODES = 96
_gl_x, _gl_w = np.polynomial.legendre.leggauss(_GL_NODES)



def super_ellipse_area(length: float, width: float, exponent: float) -> float:
    """Area of the super ellipse of eq. (2) with axes l_c and l_w [m^2].

    A = l_c l_w Gamma(1 + 1/k)^2 / Gamma(1 + 2/k)   (0.90897 l_c l_w for k = 3.5).
    """
    g1 = special.gamma(1.0 + 1.0 / exponent)
    return length * width * g1 * g1 / special.gamma(1.0 + 2.0 / exponent)


def super_ellipse_width(x, length: float, width: float, exponent: float):
    """Width of the patch at distance x from its centre, from eq. (2) [m]."""
    u = np.minimum(np.abs(2.0 * np.asarray(x, dtype=float) / length), 1.0)
    return width * (1.0 - u ** exponent) ** (1.0 / exponent)


def loaded_width_elliptic(width: float, section_height: float, deflection: float) -> float:
    """Contact width of the elliptic model, eq. (7): l_w = sqrt(b^2 + 2 h z_p - z_p^2) [m].

    From eq. (6): the ellipse of axes (b, h) keeps its (approximate) perimeter when its minor
    axis becomes h - z_p.
    """
    return math.sqrt(width * width + 2.0 * section_height * deflection - deflection * deflection)


def arc_geometry(alpha: float, r0: float, deflection: float) -> tuple[float, float]:
    """(beta [rad], r_d [m]) from alpha by eqs. (1) and (11); NaN if alpha is too small.

    The undeformed circle must reach below the deflected tread: r0 (1 - cos alpha) > z_p.
    """
    rise = r0 * (1.0 - math.cos(alpha)) - deflection
    if rise <= 0.0:
        return math.nan, math.nan
    beta = 2.0 * math.atan(rise / (r0 * math.sin(alpha)))
    return beta, r0 * math.sin(alpha) / math.sin(beta)


def soil_reaction(beta: float, r_d: float, width: float, p: SIParameters) -> float:
    """Vertical soil reaction of the patch: the left-hand integral of eqs. (5) and (9) [N].

    ∫_0^{2beta} p(phi) b(phi) r_d cos(beta - phi) dphi with p = k z^n (eq. 3),
    z = r_d (cos(beta - phi) - cos beta), b(phi) the super-ellipse width (eq. 2) at
    x = r_d sin(phi - beta).  Symmetric about phi = beta; 96-point Gauss-Legendre on
    theta = phi - beta in (0, beta) (agrees with adaptive quadrature to < 1e-6, test_contact).
    """
    theta = 0.5 * beta * (_gl_x + 1.0)
    ct = np.cos(theta)
    z = r_d * (ct - math.cos(beta))
    u = np.sin(theta) / math.sin(beta)
    b = width * (1.0 - np.minimum(u, 1.0) ** p.super_ellipse_exponent) ** (
        1.0 / p.super_ellipse_exponent)
    integrand = pressure_sinkage(z, p.k, p.n, p.sinkage_scale) * b * r_d * ct
    return 2.0 * 0.5 * beta * float(np.dot(_gl_w, integrand))


def volume_change_elliptic(alpha, beta, r_d, width, loaded_width, p: SIParameters) -> float:
    """Tyre volume change of the elliptic model, eq. (8) [m^3].

    ΔV_p = pi/2 [alpha r0 b h - beta r_d l_w (h - z_p)]: the elliptic section (b, h) swept
    along the undeformed arc 2 alpha r0, minus the deformed section (l_w, h - z_p) swept
    along the flattened arc 2 beta r_d.
    """
    h, zp = p.section_height, p.deflection
    return 0.5 * math.pi * (alpha * p.r0 * width * h - beta * r_d * loaded_width * (h - zp))


def volume_change_constant(alpha, beta, r_d, width, p: SIParameters) -> float:
    """Tyre volume change of the constant-width model [m^3] (eq. 5's q_p term / q_p).

    ``p.constant_volume`` selects the reading (docs/model.md "ΔV_p of the constant model"):

    * ``rectangle`` (default): the constant section b x h swept along the arc-length change,
      ΔV = b h (2 alpha r0 - 2 beta r_d) -- eq. (8) with the section kept constant and
      rectangular (the width b "considered constant", fig. 2).
    * ``ellipse``: the same with the elliptic section of table 1's width,
      ΔV = pi/4 b_section h (2 alpha r0 - 2 beta r_d).
    * ``eq5``: eq. (5) as printed, ΔV = 4/3 b (alpha^3 r0^2 - beta^3 r_d^2); with
      q_p = 27000 kN/m^3 it balances at l_c = 0.92 m, far from table 4.
    """
    arc_change = 2.0 * alpha * p.r0 - 2.0 * beta * r_d
    if p.constant_volume == "rectangle":
        return width * p.section_height * arc_change
    if p.constant_volume == "ellipse":
        return 0.25 * math.pi * p.section_width * p.section_height * arc_change
    if p.constant_volume == "eq5":
        return 4.0 / 3.0 * width * (alpha ** 3 * p.r0 ** 2 - beta ** 3 * r_d ** 2)
    raise ModelError(f"unknown model.constant_volume {p.constant_volume!r}",
                     "model.constant_volume")


@dataclass(frozen=True)
class ContactSolution:
    """The solved contact patch (SI units) -- the program screen of fig. 4 / table 4."""

    deformation: str           # 'constant' | 'elliptic'
    contact_length: float      # l_c [m], eq. (1)
    contact_width: float       # l_w [m], eq. (7) or b
    area: float                # A [m^2], super ellipse (eq. 2)
    deflection: float          # z_p [m] (input)
    deflection_check: float    # z_p recomputed by eq. (11) [m] (= input to solver tolerance)
    sinkage: float             # z_c [m], eq. (10)
    arc_radius: float          # r_d [m], radius of the flattened arc
    alpha: float               # [rad]
    beta: float                # centre half-angle of the patch [rad]
    soil_reaction: float       # vertical soil reaction, eq. (4) left [N]
    volume_change: float       # ΔV_p [m^3]
    mean_pressure: float       # G / A [Pa]
    peak_pressure: float       # k z_c^n at the patch centre (lug tips) [Pa]
    band_pressure: float       # k (z_c - lug height)^n at the centre, tread band [Pa]
    tau_max: float             # [Pa], eq. (12) (see model.tau_max)

    def for_parameters(self, p: SIParameters) -> "ContactSolution":
        """The patch with the load-dependent stresses of another parameter set.

        This patch with the load-dependent stresses of ``p`` (mean pressure G/A and
        tau_max), for a ``p`` whose geometry fields equal the solved ones
        (:func:`geometry_changes` is False).
        """
        return dataclasses.replace(self, mean_pressure=p.load / self.area,
                                   tau_max=shear_strength(p, self.area))


#: the :class:`SIParameters` fields the contact geometry depends on (``load`` too when
#: ``balance == 'load'``); a change of any other field (cohesion, friction angle, K, CI, and
#: the load in the default volume balance) keeps the solved patch: see
#: :meth:`ContactSolution.for_parameters`.
GEOMETRY_FIELDS = ("k", "n", "sinkage_scale", "r0", "section_height", "section_width",
                   "contact_width", "deflection", "volume_stiffness", "lug_height",
                   "super_ellipse_exponent", "deformation", "constant_volume", "balance")


def geometry_changes(old: SIParameters, new: SIParameters) -> bool:
    """Whether going from ``old`` to ``new`` needs a new contact solve."""
    if any(getattr(old, f) != getattr(new, f) for f in GEOMETRY_FIELDS):
        return True
    return new.balance == "load" and old.load != new.load


def shear_strength(p: SIParameters, area: float) -> float:
    """Maximum shear stress tau_max [Pa] of the patch of area ``area`` [m^2].

    ``p.tau_max == 'fitted'``: :func:`soil.tau_max_fitted` (the form that reproduces the
    paper's printed values, with a FITTED constant); ``'mohr_coulomb'``: eq. (12) with the
    mean pressure G/A.
    """
    if p.tau_max == "fitted":
        return float(tau_max_fitted(p.cohesion, p.load, area, p.friction_angle, p.n))
    return float(mohr_coulomb(p.cohesion, p.load / area, p.friction_angle))


def _balance(alpha: float, p: SIParameters, width: float, loaded_width: float) -> float:
    beta, r_d = arc_geometry(alpha, p.r0, p.deflection)
    if not math.isfinite(beta):
        return -math.inf
    reaction = soil_reaction(beta, r_d, loaded_width, p)
    if p.balance == "load":
        return reaction - p.load
    if p.deformation == "elliptic":
        dv = volume_change_elliptic(alpha, beta, r_d, width, loaded_width, p)
    else:
        dv = volume_change_constant(alpha, beta, r_d, width, p)
    return reaction - p.volume_stiffness * dv


def solve_contact(p: SIParameters, deformation: str | None = None) -> ContactSolution:
    """Solve eqs. (1), (5)/(9), (10), (11) for the contact patch.

    ``deformation`` overrides ``p.deformation``: ``constant`` (eq. 5) or ``elliptic``
    (eqs. 6-9).  Raises :class:`ModelError` when no patch satisfies the balance for
    0 < alpha < 90 deg, and also when the parameters are so extreme (tiny widths, huge
    exponents, ...) that the arithmetic overflows or the solution is not finite -- never
    ZeroDivisionError, OverflowError or a non-finite ContactSolution.
    """
    try:
        with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
            sol = _solve_contact(p, deformation)
    except (ZeroDivisionError, OverflowError, FloatingPointError) as exc:
        raise ModelError(f"no contact geometry: the parameters are numerically out of reach "
                         f"({type(exc).__name__}: {exc}); check the tyre and soil "
                         f"parameters") from None
    bad = [k for k, v in vars(sol).items() if isinstance(v, float) and not math.isfinite(v)]
    if bad or not (sol.area > 0.0 and sol.contact_length > 0.0 and sol.contact_width > 0.0):
        raise ModelError(f"no usable contact geometry: {', '.join(bad) or 'area'} "
                         f"{'is' if len(bad) < 2 else 'are'} not finite / positive (check "
                         f"tyre.contact_width_m, tyre.super_ellipse_exponent, soil.k, soil.n, "
                         f"tyre.load_kn)")
    return sol


def _solve_contact(p: SIParameters, deformation: str | None = None) -> ContactSolution:
    deformation = deformation or p.deformation
    if deformation not in ("constant", "elliptic"):
        raise ModelError(f"unknown deformation model {deformation!r} (constant | elliptic)",
                         "model.deformation")
    p = p.replace(deformation=deformation)
    width = p.contact_width
    if deformation == "elliptic":
        loaded_width = loaded_width_elliptic(width, p.section_height, p.deflection)
    else:
        loaded_width = width
    if p.deflection >= p.r0:
        raise ModelError("tyre.deflection_m must be less than the unloaded radius",
                         "tyre.deflection_m")
    alpha_min = math.acos(1.0 - p.deflection / p.r0)
    # scan for the first sign change of the balance, then refine with Brent's method
    grid = alpha_min + (0.5 * math.pi - alpha_min) * np.linspace(0.0, 1.0, 90)[1:] ** 2
    f_prev, a_prev = -math.inf, alpha_min
    root = None
    for a in grid:
        f = _balance(float(a), p, width, loaded_width)
        if not math.isfinite(f) and f > 0:
            break
        if f_prev < 0.0 <= f:
            lo = a_prev if math.isfinite(f_prev) else alpha_min * (1 + 1e-12) + 1e-12
            try:
                root = optimize.brentq(_balance, lo, float(a), args=(p, width, loaded_width),
                                       xtol=1e-13, rtol=1e-12, maxiter=200)
            except (ValueError, RuntimeError):     # NaN at an end, no convergence
                root = None
            if root is not None and not math.isfinite(root):
                root = None
            break
        f_prev, a_prev = f, float(a)
    if root is None:
        what = "the load G" if p.balance == "load" else "q_p * dV_p (tyre.volume_stiffness_kn_m3)"
        raise ModelError(
            f"no contact geometry: the soil reaction never balances {what} for a contact "
            f"half-angle below 90 deg (check soil.k, soil.n, tyre.deflection_m, "
            f"model.sinkage_unit)")
    alpha = root
    beta, r_d = arc_geometry(alpha, p.r0, p.deflection)
    length = 2.0 * p.r0 * math.sin(alpha)
    area = float(super_ellipse_area(length, loaded_width, p.super_ellipse_exponent))
    reaction = soil_reaction(beta, r_d, loaded_width, p)
    if deformation == "elliptic":
        dv = volume_change_elliptic(alpha, beta, r_d, width, loaded_width, p)
    else:
        dv = volume_change_constant(alpha, beta, r_d, width, p)
    sinkage = p.r0 - p.deflection - p.r0 * math.cos(alpha)
    mean_pressure = p.load / area
    tau = shear_strength(p, area)
    return ContactSolution(
        deformation=deformation,
        contact_length=length,
        contact_width=loaded_width,
        area=area,
        deflection=p.deflection,
        deflection_check=p.r0 * (1 - math.cos(alpha)) - r_d * (1 - math.cos(beta)),
        sinkage=sinkage,
        arc_radius=r_d,
        alpha=alpha,
        beta=beta,
        soil_reaction=reaction,
        volume_change=dv,
        mean_pressure=mean_pressure,
        peak_pressure=float(pressure_sinkage(sinkage, p.k, p.n, p.sinkage_scale)),
        band_pressure=float(pressure_sinkage(sinkage - p.lug_height, p.k, p.n, p.sinkage_scale)),
        tau_max=float(tau),
    )


def pressure_distribution(contact: ContactSolution, p: SIParameters, nx: int = 41,
                          ny: int = 21):
    """Normal pressure over the patch (the pressure file the paper's program writes).

    Returns a dict of arrays on an ``nx`` x ``ny`` grid centred on the patch:
    ``x`` [m] along travel, ``y`` [m] across, ``sinkage`` z(x) [m] of the lug tips,
    ``lug_pressure`` k z^n [Pa] and ``band_pressure`` k (z - lug height)^n [Pa] (equal when
    the lug height is 0), 0 outside the super ellipse; and the area means
    ``mean_lug_pressure``, ``mean_band_pressure`` [Pa] over the patch.
    """
    half_l, half_w = contact.contact_length / 2, contact.contact_width / 2
    x = np.linspace(-half_l, half_l, nx)
    y = np.linspace(-half_w, half_w, ny)
    theta = np.arcsin(np.clip(x / contact.arc_radius, -1, 1))
    z = contact.arc_radius * (np.cos(theta) - math.cos(contact.beta))
    inside = (np.abs(2 * x[:, None] / contact.contact_length) ** p.super_ellipse_exponent
              + np.abs(2 * y[None, :] / contact.contact_width) ** p.super_ellipse_exponent) <= 1
    lug = np.where(inside, pressure_sinkage(z, p.k, p.n, p.sinkage_scale)[:, None], 0.0)
    band = np.where(inside, pressure_sinkage(z - p.lug_height, p.k, p.n,
                                             p.sinkage_scale)[:, None], 0.0)
    # area means by Gauss-Legendre along x, weighting each strip by its super-ellipse width
    xs = half_l * _gl_x
    ws = super_ellipse_width(xs, contact.contact_length, contact.contact_width,
                             p.super_ellipse_exponent) * half_l * _gl_w
    zs = contact.arc_radius * (np.cos(np.arcsin(np.clip(xs / contact.arc_radius, -1, 1)))
                               - math.cos(contact.beta))
    mean_lug = float(np.dot(ws, pressure_sinkage(zs, p.k, p.n, p.sinkage_scale)) / ws.sum())
    mean_band = float(np.dot(ws, pressure_sinkage(zs - p.lug_height, p.k, p.n,
                                                  p.sinkage_scale)) / ws.sum())
    return {"x": x, "y": y, "sinkage": z, "lug_pressure": lug, "band_pressure": band,
            "mean_lug_pressure": mean_lug, "mean_band_pressure": mean_band}
