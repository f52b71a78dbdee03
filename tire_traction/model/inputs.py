"""The model's input: one parameter set in SI units.

:class:`SIParameters` is what every model of :mod:`tire_traction.model` is built from.  It is
produced from the paper-unit parameter names (``soil.k`` in kPa/cm^n, ``tyre.load_kn`` in kN,
...) by :func:`tire_traction.config.to_si`, the one place where units are converted; the
model itself never sees a parameter name or a params file.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = ["SIParameters"]


@dataclass(frozen=True)
class SIParameters:
    """The model's inputs in SI units (converted once from the paper-unit names).

    Attributes
    ----------
    k : float
        Pressure-sinkage modulus [Pa / unit^n], with ``unit`` given by ``sinkage_scale``.
    n : float
        Pressure-sinkage exponent [-] (eq. 3).
    sinkage_scale : float
        z [m] times this is z in the unit k refers to [unit/m] (100 for k per cm^n).
    cohesion : float
        Soil cohesion c [Pa] (eq. 12).
    friction_angle : float
        Angle of internal friction gamma [rad] (eq. 12).
    shear_modulus : float
        Shear deformation modulus K [m] (eq. 13).
    cone_index : float
        Cone index CI [Pa] (eq. 15).
    load : float
        Vertical wheel load G [N].
    r0 : float
        Unloaded tyre radius [m].
    section_height : float
        Tyre section height h [m].
    section_width : float
        Tyre section width [m] (table 1; Bn when ``bn_width == 'section'``).
    contact_width : float
        Undeflected contact width b [m] (eqs. 2, 5, 7, 8).
    deflection : float
        Tyre deflection z_p [m] (an input: eqs. 10 and 11 are one equation).
    volume_stiffness : float
        Tyre volume stiffness q_p [N/m^3] (eq. 4).
    lug_height : float
        Lug height [m].
    super_ellipse_exponent : float
        Exponent of the super-ellipse patch [-] (eq. 2).
    deformation, constant_volume, tau_max, shear, bn_width, balance : str
        The documented readings of the paper (docs/model.md), ``model.*`` parameters.
    """

    k: float
    n: float
    sinkage_scale: float
    cohesion: float
    friction_angle: float
    shear_modulus: float
    cone_index: float
    load: float
    r0: float
    section_height: float
    section_width: float
    contact_width: float
    deflection: float
    volume_stiffness: float
    lug_height: float
    super_ellipse_exponent: float
    deformation: str = "elliptic"
    constant_volume: str = "rectangle"
    tau_max: str = "fitted"
    shear: str = "mid_patch"
    bn_width: str = "section"
    balance: str = "volume"

    def replace(self, **changes) -> "SIParameters":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    @property
    def bn_width_m(self) -> float:
        """The width b of the wheel numeric Bn (eq. 15) [m], per ``bn_width``."""
        return self.section_width if self.bn_width == "section" else self.contact_width
