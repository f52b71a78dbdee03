"""The parameter contract shared by the CLI, the replay tool and the estimator node.

Every model parameter has one name, one default (the paper's case, see
:mod:`tire_traction.config.presets`), one unit and one allowed range.  Names carry the paper's
units (kN, kPa, degrees) so that a soil report's numbers can be typed in as printed;
:func:`to_si` converts them once, at the edge, into the SI values the model uses.

Parameter files are ROS 2 params YAML, the same file the node takes::

    /**:
      ros__parameters:
        soil:
          k: 55.0          # nested keys ...
        tyre.load_kn: 11.75  # ... or dotted keys, both accepted

Impossible values raise :class:`~tire_traction.errors.ParameterError`, a
:class:`ValueError` naming the parameter, the value and the allowed range.  Reading params
files is :mod:`tire_traction.config.params_file`.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Mapping

from ..errors import ParameterError
from ..model import KIND_CHOICES, SEMI_EMPIRICAL_KINDS, SIParameters, build, build_all
from .spec import ParamSpec, check_value, spec_table

__all__ = [
    "ParameterError",
    "ParamSpec",
    "PARAMETERS",
    "MODEL_PARAMETER_NAMES",
    "defaults",
    "validate",
    "to_si",
    "unknown_message",
    "build_model",
    "build_models",
]


def _f(name, default, unit, description, lo=None, hi=None, lo_inc=True, hi_inc=True):
    return ParamSpec(name, "double", float(default), unit, description, lo, hi, lo_inc, hi_inc,
                     group="model")


def _s(name, default, description, choices):
    return ParamSpec(name, "string", default, "", description, choices=tuple(choices),
                     group="model")


#: Ordered mapping name -> :class:`~tire_traction.config.spec.ParamSpec`.  Defaults are the
#: paper's case (table 1, table 3, table 4's z_p and q_p); the ``model.*`` switches select
#: the documented interpretations of the paper (docs/model.md).
PARAMETERS: dict[str, ParamSpec] = spec_table([
    _f("soil.k", 55.0, "kPa/cm^n",
       "pressure-sinkage modulus k of p = k z^n (eq. 3), with z in centimetres "
       "(see model.sinkage_unit)", 0.0, 1.0e6, lo_inc=False),
    _f("soil.n", 1.3, "-", "pressure-sinkage exponent n (eq. 3)", 0.0, 5.0, lo_inc=False),
    _f("soil.cohesion_kpa", 25.0, "kPa", "soil cohesion c (eq. 12)", 0.0, 1000.0),
    _f("soil.friction_angle_deg", 32.0, "deg", "angle of internal friction (eq. 12)",
       0.0, 90.0, lo_inc=False, hi_inc=False),
    _f("soil.shear_modulus_m", 0.05, "m", "shear deformation modulus K (eq. 13)",
       0.0, 10.0, lo_inc=False),
    _f("soil.cone_index_kpa", 970.0, "kPa", "cone index CI (eq. 15)", 0.0, 1.0e5, lo_inc=False),
    _f("tyre.load_kn", 11.75, "kN", "vertical load G on the wheel (eqs. 4, 14, 15)",
       0.0, 1000.0, lo_inc=False),
    _f("tyre.outer_diameter_m", 1.58, "m", "unloaded outer diameter d = 2 r0", 0.0, 10.0,
       lo_inc=False),
    _f("tyre.section_height_m", 0.307, "m", "section height h (eqs. 7-9, 15)", 0.0, 5.0,
       lo_inc=False),
    _f("tyre.section_width_m", 0.370, "m",
       "section width of the tyre (table 1); used for Bn when model.bn_width = section",
       0.0, 5.0, lo_inc=False),
    _f("tyre.contact_width_m", 0.300, "m",
       "undeflected contact width b: minor axis of the super ellipse (eq. 2) and b of "
       "eqs. 5, 7, 8", 0.0, 5.0, lo_inc=False),
    _f("tyre.deflection_m", 0.02, "m",
       "tyre deflection z_p under load (input: eqs. 10 and 11 are one equation)",
       0.0, 5.0, lo_inc=False),
    _f("tyre.volume_stiffness_kn_m3", 27000.0, "kN/m^3",
       "tyre volume stiffness q_p (eq. 4)", 0.0, 1.0e9, lo_inc=False),
    _f("tyre.lug_height_m", 0.0, "m",
       "lug height; > 0 splits the pressure into lug and tread-band pressure", 0.0, 1.0),
    _f("tyre.super_ellipse_exponent", 3.5, "-", "super-ellipse exponent of the patch (eq. 2)",
       1.0, 50.0, lo_inc=False),
    _s("model.deformation", "elliptic",
       "tyre deformation model: constant section width (eq. 5) or elliptic "
       "cross-section widening under load (eqs. 6-9)", ("constant", "elliptic")),
    _s("model.constant_volume", "rectangle",
       "volume change of the constant-width model: rectangle b*h times the arc-length "
       "change (default), ellipse pi/4*b_section*h times it, or eq5 as printed",
       ("rectangle", "ellipse", "eq5")),
    _s("model.tau_max", "fitted",
       "maximum shear stress: 'fitted' = c + tan(phi)*C*(G/A)^(1/n), C fitted to table 4 "
       "and fig. 4 (labelled fit); 'mohr_coulomb' = c + (G/A) tan(phi) (eq. 12 with the "
       "mean pressure)", ("fitted", "mohr_coulomb")),
    _s("model.shear", "mid_patch",
       "shear displacement of eq. 13: one displacement j = s*l_c/2 at mid-patch, or the "
       "patch integral of 1-exp(-s*x/K) over the super ellipse",
       ("mid_patch", "patch_integral")),
    _s("model.bn_width", "section",
       "width b in the wheel numeric Bn (eq. 15): tyre section width or contact width",
       ("section", "contact")),
    _s("model.balance", "volume",
       "what the soil reaction balances: q_p*dV_p (eq. 4 right-hand side, reproduces "
       "table 4) or the load G (eq. 4 left-hand side)", ("volume", "load")),
    _s("model.sinkage_unit", "cm",
       "unit of z in p = k z^n: cm (reproduces the paper) or m (eq. 3 as printed; "
       "has no geometry solution for table 3's k)", ("cm", "m")),
    _s("model.kind", "semi_empirical",
       "which model the node uses: 'semi_empirical' = this paper's model with the "
       "deformation of model.deformation; 'brixius' (Brixius 1987, ASAE D497) or "
       "'wismer_luth' (Wismer & Luth 1974) = the empirical cone-index baselines "
       "(docs/beyond.md); 'constant' / 'elliptic' name a deformation model directly",
       KIND_CHOICES),
])

MODEL_PARAMETER_NAMES = tuple(PARAMETERS)


def defaults() -> dict[str, Any]:
    """The paper's case as a flat ``{name: value}`` dict (a fresh copy)."""
    return {name: spec.default for name, spec in PARAMETERS.items()}


def validate(params: Mapping[str, Any], *, allow_unknown: bool = False) -> dict[str, Any]:
    """Check a full or partial parameter set; return the full set (defaults filled in).

    Raises :class:`ParameterError` for an unknown name (unless ``allow_unknown``), a value
    of the wrong type or outside its range, or an inconsistent combination (deflection at or
    beyond the section height, or beyond the unloaded radius).  Whether the contact geometry
    has a solution is checked by the model solve (:class:`tire_traction.errors.ModelError`).
    """
    out = defaults()
    for name, value in params.items():
        spec = PARAMETERS.get(name)
        if spec is None:
            if allow_unknown:
                continue
            raise ParameterError(unknown_message(name), name)
        out[name] = check_value(spec, value)
    if out["tyre.deflection_m"] >= out["tyre.section_height_m"]:
        raise ParameterError(
            f"parameter tyre.deflection_m = {out['tyre.deflection_m']:g} m must be less than "
            f"tyre.section_height_m = {out['tyre.section_height_m']:g} m", "tyre.deflection_m")
    if out["tyre.section_height_m"] >= out["tyre.outer_diameter_m"] / 2:
        raise ParameterError(
            f"parameter tyre.section_height_m = {out['tyre.section_height_m']:g} m must be less "
            f"than the unloaded radius {out['tyre.outer_diameter_m'] / 2:g} m",
            "tyre.section_height_m")
    return out


def unknown_message(name: str, known=None) -> str:
    """'unknown parameter X (did you mean Y?)' against PARAMETERS (or ``known``)."""
    import difflib

    close = difflib.get_close_matches(name, list(known or PARAMETERS), n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    return f"unknown parameter {name!r}{hint}"


def to_si(params: Mapping[str, Any]) -> SIParameters:
    """Validate ``params`` (paper units) and convert to :class:`SIParameters`."""
    p = validate(params, allow_unknown=True)
    return SIParameters(
        k=p["soil.k"] * 1e3,
        n=p["soil.n"],
        sinkage_scale=100.0 if p["model.sinkage_unit"] == "cm" else 1.0,
        cohesion=p["soil.cohesion_kpa"] * 1e3,
        friction_angle=math.radians(p["soil.friction_angle_deg"]),
        shear_modulus=p["soil.shear_modulus_m"],
        cone_index=p["soil.cone_index_kpa"] * 1e3,
        load=p["tyre.load_kn"] * 1e3,
        r0=p["tyre.outer_diameter_m"] / 2,
        section_height=p["tyre.section_height_m"],
        section_width=p["tyre.section_width_m"],
        contact_width=p["tyre.contact_width_m"],
        deflection=p["tyre.deflection_m"],
        volume_stiffness=p["tyre.volume_stiffness_kn_m3"] * 1e3,
        lug_height=p["tyre.lug_height_m"],
        super_ellipse_exponent=p["tyre.super_ellipse_exponent"],
        deformation=p["model.deformation"],
        constant_volume=p["model.constant_volume"],
        tau_max=p["model.tau_max"],
        shear=p["model.shear"],
        bn_width=p["model.bn_width"],
        balance=p["model.balance"],
    )


def build_model(params: Mapping[str, Any], kind: str | None = None):
    """The one model a parameter set names (paper units, validated).

    ``kind`` is any of :data:`tire_traction.model.KIND_CHOICES`; by default it is
    ``model.kind`` (``semi_empirical``: the deformation of ``model.deformation``).
    Raises ParameterError (validation) or ModelError (no solution).
    """
    si = to_si(params)
    return build(si, kind or validate(params, allow_unknown=True)["model.kind"])


def build_models(params: Mapping[str, Any], kinds: Iterable[str] = SEMI_EMPIRICAL_KINDS
                 ) -> dict:
    """One model per kind for a parameter set (paper units): ``{kind: model}``."""
    return build_all(to_si(params), kinds)
