"""The parameters of the live soil identification (``identify.*``) and of the slip advice
(``advice.*``), ROS-free: names, defaults, units, ranges, descriptions and validation.

The node declares them next to :data:`~tire_traction.config.NODE_PARAMETERS`; params files
(``--params`` of the commands, ``--ros-args --params-file`` of the node) may set them.
Names carry user units (``_pct`` = percentage points of slip, ``_s`` = seconds);
:func:`identify_settings` converts them once into SI settings (slip as a 0-1 ratio).
See docs/identification.md.

The names, defaults, units and ranges are in :data:`IDENTIFY_PARAMETERS` (``tire-traction
params --group identify``, ``--group advice``, ``--group map``; docs/node.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Mapping, Tuple

from ..errors import ParameterError
from .parameters import PARAMETERS, unknown_message
from .spec import ParamSpec, check_value, spec_table

__all__ = ["IDENTIFY_PARAMETERS", "IdentifySettings",
           "AdviceSettings", "identify_defaults", "identify_settings",
           "parse_parameter_list"]


def _b(name, default, description):
    return ParamSpec(name, "bool", default, "", description, group=name.split(".", 1)[0])


def _n(name, default, unit, description, lo, hi):
    return ParamSpec(name, "double", float(default), unit, description, lo, hi,
                     group=name.split(".", 1)[0])


def _names(name, description):
    """A list of model parameter names (a ROS string array, ``[]`` by default; a string is
    taken as a comma-separated list)."""
    return ParamSpec(name, "string_array", (), "", description, group=name.split(".", 1)[0],
                     items="parameter names", comma_list=True)


#: name -> :class:`~tire_traction.config.spec.ParamSpec` of every ``identify.*``,
#: ``advice.*`` and ``map.*`` parameter, in declaration order
IDENTIFY_PARAMETERS: Dict[str, ParamSpec] = spec_table([
    _b("identify.enabled", False,
       "run the online soil identification on the (slip, pull) passes"),
    _names("identify.parameters",
           "model parameters to identify (paper-unit names, e.g. soil.cohesion_kpa); empty = "
           "the model's default fit: soil.cohesion_kpa, soil.shear_modulus_m (semi-empirical) "
           "or soil.cone_index_kpa (brixius, wismer_luth)"),
    _n("identify.window_s", 1800.0, "s",
       "sliding window: the fit uses the passes that ended at most this long (stamp time) "
       "before the newest one", 60.0, 604800.0),
    _b("identify.apply", False,
       "predict with the identified values once every identified parameter is determined "
       "(else, and until then, with the configured ones)"),
    _n("identify.min_slip_step_pct", 2.0, "%",
       "passes whose slips differ by less than this count as one slip level; at least as "
       "many levels as parameters are needed", 0.1, 20.0),
    _b("identify.slip_errors", True,
       "weight each pass by its total uncertainty: the force SE and the slip SE carried "
       "through the pull curve's slope (false: the force SE only, exactly calibrate's "
       "weights)"),
    _n("identify.se_shrinkage", 0.5, "-",
       "each pass's SE (from its 9 windows) is pulled this far toward the pooled model SE = "
       "r |F| (r: the window's median relative SE); 0 = the passes' own SEs, exactly "
       "calibrate's weights", 0.0, 1.0),
    _n("identify.outlier_threshold", 4.0, "-",
       "a pass whose studentised residual (robust scale) exceeds this is set aside (at most "
       "20 % of the passes); 0 = no screening", 0.0, 100.0),
    _b("advice.enabled", False,
       "publish ~/optimal_slip and the slip advice status in /diagnostics"),
    _n("advice.slip_high_margin_pct", 5.0, "%",
       "the advice WARNs when the slip is more than this above the slip of best tractive "
       "efficiency (percentage points)", 0.0, 100.0),
    _n("advice.slip_low_margin_pct", 5.0, "%",
       "the advice WARNs when the slip is more than this below the slip of best tractive "
       "efficiency (percentage points)", 0.0, 100.0),
    _n("advice.averaging_s", 10.0, "s",
       "time constant of the exponential average of the slip the advice compares (0 = the "
       "mean of the last advice period)", 0.0, 3600.0),
    _n("advice.period_s", 1.0, "s",
       "one slip advice (~/optimal_slip, the slip advice status) per this much stamp time of "
       "the inputs: the mean slip of each such period is compared", 0.05, 3600.0),
    _names("map.parameters",
           "tire-traction map (docs/field.md): the soil parameters identified per map cell, "
           "the others held at their configured values (the node does not use it); empty = "
           "soil.cohesion_kpa"),
])


_D = {n: s.default for n, s in IDENTIFY_PARAMETERS.items()}    # the defaults, one place


@dataclass(frozen=True)
class IdentifySettings:
    """The ``identify.*`` parameters, SI (slip as a 0-1 ratio); the defaults are the specs'."""

    enabled: bool = _D["identify.enabled"]
    parameters: Tuple[str, ...] = _D["identify.parameters"]     #: () = the model's default fit
    window_s: float = _D["identify.window_s"]                   #: [s]
    apply: bool = _D["identify.apply"]
    min_slip_step: float = _D["identify.min_slip_step_pct"] / 100.0     #: [-]
    outlier_threshold: float = _D["identify.outlier_threshold"]  #: [-], 0 = no screening
    slip_errors: bool = _D["identify.slip_errors"]              #: effective-variance weights
    se_shrinkage: float = _D["identify.se_shrinkage"]           #: [-] toward the pooled model


@dataclass(frozen=True)
class AdviceSettings:
    """The ``advice.*`` parameters, SI (slip as a 0-1 ratio); the defaults are the specs'."""

    enabled: bool = _D["advice.enabled"]
    slip_high_margin: float = _D["advice.slip_high_margin_pct"] / 100.0    #: [-]
    slip_low_margin: float = _D["advice.slip_low_margin_pct"] / 100.0      #: [-]
    averaging_s: float = _D["advice.averaging_s"]               #: [s]
    period_s: float = _D["advice.period_s"]                     #: [s] of stamp time


def identify_defaults() -> Dict[str, Any]:
    """``{name: default}`` of every ``identify.*`` / ``advice.*`` / ``map.*`` parameter (a
    fresh copy; the lists as lists, as ROS holds them)."""
    return {n: s.default_value() for n, s in IDENTIFY_PARAMETERS.items()}


def parse_parameter_list(value, what: str = "identify.parameters") -> Tuple[str, ...]:
    """A list of model parameter names from a sequence of strings or a comma-separated
    string (the spec of ``what``: :func:`~tire_traction.config.spec.check_value`); each must
    be a numeric model parameter, none twice.  ParameterError otherwise."""
    names = check_value(IDENTIFY_PARAMETERS[what], value)
    for n in names:
        spec = PARAMETERS.get(n)
        if spec is None:
            raise ParameterError(f"parameter {what}: {unknown_message(n)}", what)
        if spec.type != "double":
            raise ParameterError(f"parameter {what}: {n} is a choice "
                                 f"({spec.range_text()}), not a number that can be "
                                 f"identified", what)
    return names


def identify_settings(params: Mapping[str, Any]) -> Tuple[IdentifySettings, AdviceSettings]:
    """Validate the ``identify.*`` / ``advice.*`` entries of ``params`` (others ignored,
    missing ones default) and return the SI settings.  Raises ParameterError naming the
    parameter, the value and the allowed range."""
    v: Dict[str, Any] = {}
    for name, spec in IDENTIFY_PARAMETERS.items():
        value = params.get(name, spec.default)
        v[name] = (parse_parameter_list(value, name) if spec.type == "string_array"
                   else check_value(spec, value))
    ident = IdentifySettings(
        enabled=v["identify.enabled"], parameters=v["identify.parameters"],
        window_s=v["identify.window_s"], apply=v["identify.apply"],
        min_slip_step=v["identify.min_slip_step_pct"] / 100.0,
        outlier_threshold=v["identify.outlier_threshold"],
        slip_errors=v["identify.slip_errors"], se_shrinkage=v["identify.se_shrinkage"])
    advice = AdviceSettings(
        enabled=v["advice.enabled"], slip_high_margin=v["advice.slip_high_margin_pct"] / 100.0,
        slip_low_margin=v["advice.slip_low_margin_pct"] / 100.0,
        averaging_s=v["advice.averaging_s"], period_s=v["advice.period_s"])
    return ident, advice
