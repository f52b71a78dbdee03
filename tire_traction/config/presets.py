"""Parameter presets in the paper's units (the names of
:mod:`tire_traction.config.parameters`).

``U650_SANDY_LOAM`` is the paper's case and equals :func:`tire_traction.config.defaults`:
the U-650 tractor's driving wheel 14.00-38 (table 1) on the sandy loam of table 3, super-ellipse
exponent 3.5, z_p = 0.02 m (table 4), q_p = 27000 kN/m^3 (fig. 4).  The contact width is
0.300 m, not table 1's 0.370 m section width: table 4's constant l_w is 0.300 and eq. (7)
gives the elliptic l_w = 0.319 only from b = 0.300 (docs/model.md "Which width").

``FIG4_SCREEN`` is the other configuration that the program screen of fig. 4 shows:
k = 105 kPa/cm^n (its lug pressure 370.148 kPa = 105 * 2.6358^1.3), z_p = 0.03 m,
lug height 0.025 m, the elliptic model.
"""
from __future__ import annotations

from ..model.paper import FIG4
from .parameters import defaults

__all__ = ["U650_SANDY_LOAM", "FIG4_SCREEN", "PRESETS"]

U650_SANDY_LOAM = {
    "soil.k": 55.0,
    "soil.n": 1.3,
    "soil.cohesion_kpa": 25.0,
    "soil.friction_angle_deg": 32.0,
    "soil.shear_modulus_m": 0.05,
    "soil.cone_index_kpa": 970.0,
    "tyre.load_kn": 11.75,
    "tyre.outer_diameter_m": 1.58,
    "tyre.section_height_m": 0.307,
    "tyre.section_width_m": 0.370,
    "tyre.contact_width_m": 0.300,
    "tyre.deflection_m": 0.02,
    "tyre.volume_stiffness_kn_m3": 27000.0,
    "tyre.lug_height_m": 0.0,
    "tyre.super_ellipse_exponent": 3.5,
}

FIG4_SCREEN = {**U650_SANDY_LOAM, "soil.k": 105.0, "tyre.deflection_m": FIG4["deflection_set_m"],
               "tyre.lug_height_m": FIG4["lug_height_m"], "model.deformation": "elliptic"}

PRESETS = {"u650_sandy_loam": U650_SANDY_LOAM, "fig4_screen": FIG4_SCREEN}


def preset(name: str) -> dict:
    """A full parameter set: defaults updated with the named preset."""
    out = defaults()
    out.update(PRESETS[name])
    return out
