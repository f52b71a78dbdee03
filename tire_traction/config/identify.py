"""The parameters of the live soil identification (``identify.*``) and of the slip advice
(``advice.*``), ROS-free: names, defaults, units, ranges, descriptions and validation.

The node declares them next to :data:`~tire_traction.config.NODE_PARAMETERS`; params files
(``--params`` of the commands, ``--ros-args --params-file`` of the node) may set them.
Names carry user units (``_pct`` = percentage points of slip, ``_s`` = seconds);
:func:`identify_settings` converts them once into SI settings (slip as a 0-1 ratio).
See docs/identification.md.

==================================  =========  ==========================================
name                                default    meaning
==================================  =========  ==========================================
``identify.enabled``                false      run the online identifier
``identify.parameters``             ``[]``     what to identify; ``[]`` = the model's
                                               default fit (c, K; CI for the baselines)
``identify.window_s``               1800       passes ending this long before the newest
                                               one are forgotten [s]
``identify.apply``                  false      predict with the identified values once
                                               every one is determined
``identify.min_slip_step_pct``      2.0        passes closer in slip count as one slip
                                               level [%]
``identify.slip_errors``            true       weights: force SE and slip SE x slope
                                               (false: calibrate's, force SE only)
``identify.se_shrinkage``           0.5        each pass's SE pulled this far toward the
                                               pooled relative SE (0: calibrate's)
``identify.outlier_threshold``      4.0        studentised residual above which a pass is
                                               set aside [-]; 0 = no screening
``advice.enabled``                  false      the slip advice status and
                                               ``~/optimal_slip``
``advice.slip_high_margin_pct``     5.0        WARN when the slip is this far above the
                                               best slip [%]
``advice.slip_low_margin_pct``      5.0        WARN when this far below it [%]
``advice.averaging_s``              10.0       time constant of the slip the advice
                                               compares [s]; 0 = the last period's mean
``advice.period_s``                 1.0        one advice (``~/optimal_slip``) per this
                                               much stamp time [s]
``map.parameters``                  ``[]``     ``tire-traction map``: identified per cell
                                               (docs/field.md; ``[]`` = c); not used by the
                                               node
==================================  =========  ==========================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Tuple

from ..errors import ParameterError
from .parameters import PARAMETERS, unknown_message

__all__ = ["IdentifySpec", "IDENTIFY_PARAMETERS", "IDENTIFY_NODE_TABLE", "IdentifySettings",
           "AdviceSettings", "identify_defaults", "identify_settings",
           "parse_parameter_list"]


@dataclass(frozen=True)
class IdentifySpec:
    """One ``identify.*`` / ``advice.*`` parameter.

    ``type`` is ``bool``, ``float`` or ``list`` (a ROS string array); ``range`` is the
    inclusive (lo, hi) of a number, in its user unit, or None.
    """

    name: str
    default: Any
    type: type
    unit: str
    description: str
    range: Optional[Tuple[float, float]] = None
    read_only: bool = False

    def node_entry(self) -> tuple:
        """The :data:`~tire_traction.config.NODE_PARAMETERS` tuple form:
        ``(default, description [unit], range, read_only, choices)``."""
        desc = self.description + (f" [{self.unit}]" if self.unit else "")
        default = list(self.default) if self.type is list else self.default
        return (default, desc, self.range, self.read_only, ())


IDENTIFY_PARAMETERS: Dict[str, IdentifySpec] = {s.name: s for s in [
    IdentifySpec("identify.enabled", False, bool, "",
                 "run the online soil identification on the (slip, pull) passes"),
    IdentifySpec("identify.parameters", (), list, "",
                 "model parameters to identify (paper-unit names, e.g. soil.cohesion_kpa); "
                 "empty = the model's default fit: soil.cohesion_kpa, soil.shear_modulus_m "
                 "(semi-empirical) or soil.cone_index_kpa (brixius, wismer_luth)"),
    IdentifySpec("identify.window_s", 1800.0, float, "s",
                 "sliding window: the fit uses the passes that ended at most this long "
                 "(stamp time) before the newest one", (60.0, 604800.0)),
    IdentifySpec("identify.apply", False, bool, "",
                 "predict with the identified values once every identified parameter is "
                 "determined (else, and until then, with the configured ones)"),
    IdentifySpec("identify.min_slip_step_pct", 2.0, float, "%",
                 "passes whose slips differ by less than this count as one slip level; at "
                 "least as many levels as parameters are needed", (0.1, 20.0)),
    IdentifySpec("identify.slip_errors", True, bool, "",
                 "weight each pass by its total uncertainty: the force SE and the slip SE "
                 "carried through the pull curve's slope (false: the force SE only, "
                 "exactly calibrate's weights)"),
    IdentifySpec("identify.se_shrinkage", 0.5, float, "-",
                 "each pass's SE (from its 9 windows) is pulled this far toward the pooled "
                 "model SE = r |F| (r: the window's median relative SE); 0 = the passes' own "
                 "SEs, exactly calibrate's weights", (0.0, 1.0)),
    IdentifySpec("identify.outlier_threshold", 4.0, float, "-",
                 "a pass whose studentised residual (robust scale) exceeds this is set "
                 "aside (at most 20 % of the passes); 0 = no screening", (0.0, 100.0)),
    IdentifySpec("advice.enabled", False, bool, "",
                 "publish ~/optimal_slip and the slip advice status in /diagnostics"),
    IdentifySpec("advice.slip_high_margin_pct", 5.0, float, "%",
                 "the advice WARNs when the slip is more than this above the slip of best "
                 "tractive efficiency (percentage points)", (0.0, 100.0)),
    IdentifySpec("advice.slip_low_margin_pct", 5.0, float, "%",
                 "the advice WARNs when the slip is more than this below the slip of best "
                 "tractive efficiency (percentage points)", (0.0, 100.0)),
    IdentifySpec("advice.averaging_s", 10.0, float, "s",
                 "time constant of the exponential average of the slip the advice compares "
                 "(0 = the mean of the last advice period)", (0.0, 3600.0)),
    IdentifySpec("advice.period_s", 1.0, float, "s",
                 "one slip advice (~/optimal_slip, the slip advice status) per this much "
                 "stamp time of the inputs: the mean slip of each such period is compared",
                 (0.05, 3600.0)),
    IdentifySpec("map.parameters", (), list, "",
                 "tire-traction map (docs/field.md): the soil parameters identified per map "
                 "cell, the others held at their configured values (the node does not use "
                 "it); empty = soil.cohesion_kpa"),
]}

#: the same table in the NODE_PARAMETERS tuple form, for the node's declarations
IDENTIFY_NODE_TABLE: Dict[str, tuple] = {n: s.node_entry() for n, s in
                                         IDENTIFY_PARAMETERS.items()}


@dataclass(frozen=True)
class IdentifySettings:
    """The ``identify.*`` parameters, SI (slip as a 0-1 ratio)."""

    enabled: bool = False
    parameters: Tuple[str, ...] = ()      #: () = the model's default fit
    window_s: float = 1800.0              #: [s]
    apply: bool = False
    min_slip_step: float = 0.02           #: [-]
    outlier_threshold: float = 4.0        #: [-], 0 = no screening
    slip_errors: bool = True              #: effective-variance weights
    se_shrinkage: float = 0.5             #: [-] SE pulled toward the pooled model


@dataclass(frozen=True)
class AdviceSettings:
    """The ``advice.*`` parameters, SI (slip as a 0-1 ratio)."""

    enabled: bool = False
    slip_high_margin: float = 0.05        #: [-]
    slip_low_margin: float = 0.05         #: [-]
    averaging_s: float = 10.0             #: [s]
    period_s: float = 1.0                 #: [s] of stamp time


def identify_defaults() -> Dict[str, Any]:
    """``{name: default}`` of every ``identify.*`` / ``advice.*`` parameter (fresh copy)."""
    return {n: (list(s.default) if s.type is list else s.default)
            for n, s in IDENTIFY_PARAMETERS.items()}


def parse_parameter_list(value, what: str = "identify.parameters") -> Tuple[str, ...]:
    """A list of model parameter names from a sequence of strings or a comma-separated
    string; each must be a numeric model parameter, none twice.  ParameterError otherwise."""
    if isinstance(value, str):
        names = [s.strip() for s in value.split(",") if s.strip()]
    elif isinstance(value, (list, tuple)):
        names = []
        for v in value:
            if not isinstance(v, str):
                raise ParameterError(f"parameter {what} = {list(value)!r} must be a list of "
                                     f"parameter names (strings)", what)
            if v.strip():
                names.append(v.strip())
    else:
        raise ParameterError(f"parameter {what} = {value!r} must be a list of parameter "
                             f"names", what)
    for n in names:
        spec = PARAMETERS.get(n)
        if spec is None:
            raise ParameterError(f"parameter {what}: {unknown_message(n)}", what)
        if spec.type is not float:
            raise ParameterError(f"parameter {what}: {n} is a choice "
                                 f"({spec.range_text()}), not a number that can be "
                                 f"identified", what)
    if len(set(names)) != len(names):
        raise ParameterError(f"parameter {what}: a name is listed twice in "
                             f"{', '.join(names)}", what)
    return tuple(names)


def _number(spec: IdentifySpec, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"parameter {spec.name} = {value!r} must be a number in "
                             f"[{spec.range[0]:g}, {spec.range[1]:g}] {spec.unit}", spec.name)
    v = float(value)
    lo, hi = spec.range
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ParameterError(f"parameter {spec.name} = {v:g} is out of range: allowed "
                             f"[{lo:g}, {hi:g}] {spec.unit}", spec.name)
    return v


def identify_settings(params: Mapping[str, Any]) -> Tuple[IdentifySettings, AdviceSettings]:
    """Validate the ``identify.*`` / ``advice.*`` entries of ``params`` (others ignored,
    missing ones default) and return the SI settings.  Raises ParameterError naming the
    parameter, the value and the allowed range."""
    v: Dict[str, Any] = {}
    for name, spec in IDENTIFY_PARAMETERS.items():
        value = params.get(name, spec.default)
        if spec.type is bool:
            if not isinstance(value, bool):
                raise ParameterError(f"parameter {name} = {value!r} must be true or false",
                                     name)
            v[name] = value
        elif spec.type is list:
            v[name] = parse_parameter_list(value, name)
        else:
            v[name] = _number(spec, value)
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
