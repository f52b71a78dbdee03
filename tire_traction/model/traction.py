"""Traction of the driving wheel for any slip.

Gross traction from Janosi-Hanamoto shear over the contact patch (eq. 13), rolling
resistance (eqs. 14, 15), net traction F_N = F_t - R_r (ASAE S296) and traction efficiency
(eq. 16).  SI units, slip 0..1.

A :class:`TractionModel` solves the contact geometry once (:func:`contact.solve_contact`,
~ms) and then evaluates arrays of slip with a few vectorised numpy operations.
"""
from __future__ import annotations

import math

import numpy as np

from .contact import ContactSolution, geometry_changes, solve_contact, super_ellipse_width
from .curves import TractionCurve, clip_slip, like_input, traction_efficiency
from .inputs import SIParameters
from .rolling import rolling_resistance, rolling_resistance_terms, wheel_numeric
from .soil import janosi_hanamoto

__all__ = ["TractionModel"]

_SHEAR_NODES = 12


class TractionModel:
    """The semi-empirical traction model for one parameter set and deformation model.

    Parameters
    ----------
    si : SIParameters
        The parameter set (SI units); ``tire_traction.config.to_si`` makes one from the
        paper-unit parameter names.
    deformation : {'constant', 'elliptic'}, optional
        Overrides ``si.deformation``.
    contact : ContactSolution, optional
        A patch already solved for these geometry fields (used by :meth:`with_parameters`;
        not checked).

    Methods take slip as a float or an array (0..1) and return the same shape (slip rules:
    :mod:`tire_traction.model.curves`).
    """

    family = "semi_empirical"

    def __init__(self, si: SIParameters, deformation: str | None = None,
                 contact: ContactSolution | None = None):
        self.name = deformation or si.deformation
        if self.name != si.deformation:
            si = si.replace(deformation=self.name)
        self.si = si
        self.kind = self.name
        self.contact: ContactSolution = (solve_contact(si, self.name) if contact is None
                                         else contact.for_parameters(si))
        c = self.contact
        self.wheel_numeric = wheel_numeric(si.cone_index, si.bn_width_m, 2 * si.r0, si.load,
                                           si.deflection, si.section_height)
        self._shear_force = c.tau_max * c.area                  # tau_max * A [N]
        # eq. (14) as R_r = rr0 + rr1 * s, precomputed for the hot path
        a, b = rolling_resistance_terms(self.wheel_numeric)
        self._rr0 = si.load * a
        self._rr1 = si.load * b
        if si.shear == "mid_patch":
            self._j_per_slip = 0.5 * c.contact_length           # j = s l_c / 2 [m]
            # -j/K per unit slip; bounded so that 0 * it stays 0 for a vanishing K
            self._exp_per_slip = max(-self._j_per_slip / si.shear_modulus, -1e300)
        else:
            # x from the leading edge at Gauss-Legendre nodes, weights = strip areas / A
            nodes, weights = np.polynomial.legendre.leggauss(_SHEAR_NODES)
            xs = 0.5 * c.contact_length * (nodes + 1.0)
            ws = 0.5 * c.contact_length * weights
            strip = super_ellipse_width(xs - 0.5 * c.contact_length, c.contact_length,
                                        c.contact_width, si.super_ellipse_exponent) * ws
            self._x_nodes = xs
            self._x_weights = strip / strip.sum()

    def with_parameters(self, si: SIParameters) -> "TractionModel":
        """The model for another parameter set, re-solved only where needed.

        The model for another parameter set, re-solving the contact patch only when a
        field it depends on changed (:func:`contact.geometry_changes`): a new cohesion,
        friction angle, K, cone index or (in the default volume balance) load costs
        microseconds, not a solve.
        """
        same = not geometry_changes(self.si, si.replace(deformation=self.name))
        return TractionModel(si, self.name, self.contact if same else None)

    def at_load(self, load: float) -> "TractionModel":
        """The model with the wheel load G = ``load`` [N] (see :meth:`with_parameters`)."""
        return self.with_parameters(self.si.replace(load=float(load)))

    # -- eq. (13) over the patch -------------------------------------------------------
    def _gross(self, s: np.ndarray) -> np.ndarray:
        """F_t for clipped slip ``s`` (a new array)."""
        if self.si.shear == "mid_patch":
            # janosi_hanamoto(tau_max A, s l_c/2, K), fused in place
            out = s * self._exp_per_slip
            np.expm1(out, out=out)
            out *= -self._shear_force
            return out
        return janosi_hanamoto(self._shear_force, np.multiply.outer(s, self._x_nodes),
                               self.si.shear_modulus) @ self._x_weights

    def gross_traction(self, slip):
        """Gross traction F_t = tau_max A mean(1 - exp(-j/K)) over the patch [N] (eq. 13).

        ``model.shear = mid_patch``: one shear displacement j = s l_c / 2 (the patch
        centre); ``patch_integral``: j = s x with x from the leading edge, averaged over the
        super-ellipse area (12-point Gauss-Legendre along the patch).
        """
        return like_input(self._gross(clip_slip(slip)), slip)

    def rolling_resistance(self, slip):
        """Rolling resistance R_r, eq. (14) [N] (:func:`rolling.rolling_resistance`)."""
        s = clip_slip(slip)
        return like_input(s * self._rr1 + self._rr0, slip)

    def net_traction(self, slip):
        """Net traction F_N = F_t - R_r (ASAE S296) [N]."""
        s = clip_slip(slip)
        net = self._gross(s)
        net -= s * self._rr1
        net -= self._rr0
        return like_input(net, slip)

    def efficiency(self, slip):
        """Traction efficiency, eq. (16): eta = (1 - s)(1 - R_r / F_t) [-].

        0 where F_t <= R_r (no net pull: nothing is delivered), including s = 0.
        """
        return self.predict(slip)[1]

    def predict(self, slip):
        """(net traction [N], efficiency [-]) in one pass: what the node publishes.

        Same values as :meth:`net_traction` and :meth:`efficiency`, bit for bit, with every
        intermediate array reused in place: two arrays are allocated (the results), one
        ``expm1`` and ten cheap passes (the efficiency rule of eq. 16 as
        ``max((1 - s) F_N / F_t, 0)``, which is 0 where F_N <= 0 and keeps NaN).
        """
        if self.si.shear != "mid_patch":
            s = clip_slip(slip)
            ft = self._gross(s)
            net = s * self._rr1
            net += self._rr0
            np.subtract(ft, net, out=net)                      # F_N = F_t - R_r
            return like_input(net, slip), like_input(traction_efficiency(s, ft, net), slip)
        s = clip_slip(slip)                      # a new array: reused as the work buffer
        ft = np.multiply(s, self._exp_per_slip)
        np.expm1(ft, out=ft)
        ft *= -self._shear_force                 # F_t = tau_max A (1 - exp(-s l_c / 2K))
        ft += 0.0                                # -0.0 (from slip -0.0) -> +0.0: F_N/F_t = -inf
        net = np.multiply(s, -self._rr1)
        net -= self._rr0
        net += ft                                # F_N = F_t - R_r (eq. 14)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            eta = np.divide(net, ft)
        np.subtract(1.0, s, out=s)
        eta *= s                                 # eq. 16: (1 - s) F_N / F_t
        np.maximum(eta, 0.0, out=eta)            # 0 where F_N <= 0 (F_t >= 0); NaN stays
        return like_input(net, slip), like_input(eta, slip)

    def predict_one(self, slip: float) -> tuple[float, float]:
        """:meth:`predict` for one float slip, in plain floats.

        The node's per-message path: ~1 µs instead of ~30 µs through numpy.
        """
        ft, rr = self.forces_one(slip)
        if ft != ft:
            return math.nan, math.nan
        net = ft - rr
        s = min(max(float(slip), 0.0), 1.0)
        return net, ((1.0 - s) * net / ft if net > 0.0 else 0.0)

    def forces_one(self, slip: float) -> tuple[float, float]:
        """Gross traction F_t and rolling resistance R_r [N] for one float slip.

        (gross traction F_t [N], rolling resistance R_r [N]) for one float slip (clipped;
        NaN gives NaN): the terms the tractor level adds up.
        """
        s = float(slip)
        if s != s:
            return math.nan, math.nan
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        if self.si.shear == "mid_patch":
            ft = -self._shear_force * math.expm1(s * self._exp_per_slip)
        else:
            ft = float(self._gross(np.array([s]))[0])
        return ft, self._rr0 + self._rr1 * s

    def curve(self, slip) -> TractionCurve:
        """All quantities over an array of slip."""
        s = clip_slip(slip)
        ft = self._gross(s)
        rr = rolling_resistance(self.si.load, self.wheel_numeric, s)
        net = ft - rr
        return TractionCurve(s, ft, rr, net, traction_efficiency(s, ft, net))

    def __repr__(self) -> str:
        c = self.contact
        return (f"TractionModel({self.name}: l_c={c.contact_length:.4f} m, "
                f"l_w={c.contact_width:.4f} m, A={c.area:.4f} m^2, "
                f"tau_max={c.tau_max / 1e3:.2f} kPa, Bn={self.wheel_numeric:.2f})")
