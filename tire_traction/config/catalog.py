"""Every parameter the node and the commands accept, in one table, and the one check of a
parameter set that the node's start-up and ``tire-traction estimate`` share.

:data:`ALL_PARAMETERS` holds the :class:`~tire_traction.config.spec.ParamSpec` of the model's
(:data:`PARAMETERS`), the node's (:data:`NODE_PARAMETERS`), the vehicle's and axles'
(:data:`VEHICLE_PARAMETERS`), the identification's, slip advice's and field map's
(:data:`IDENTIFY_PARAMETERS`) and the two every rclpy node has (``use_sim_time``,
``start_type_description_service``).  ``tire-traction params`` prints it; docs/node.md's
parameter tables are generated from it (:func:`markdown_tables`; test/test_docs.py checks
they are current); :func:`validate_parameters` checks a parameter set against it.
"""
from __future__ import annotations

from typing import Any, Dict, List, Mapping

from ..errors import ParameterError
from .identify import IDENTIFY_PARAMETERS, identify_settings
from .node import NODE_PARAMETERS, ROS_PARAMETERS
from .parameters import PARAMETERS, unknown_message, validate
from .spec import GROUPS, ParamSpec, check_value, spec_table
from .vehicle import VEHICLE_PARAMETERS, validate_vehicle

__all__ = ["ALL_PARAMETERS", "GROUPS", "parameter_rows", "markdown_tables",
           "validate_parameters"]

#: name -> spec of every parameter, grouped as :data:`~tire_traction.config.spec.GROUPS`
ALL_PARAMETERS: Dict[str, ParamSpec] = spec_table(sorted(
    [*PARAMETERS.values(), *NODE_PARAMETERS.values(), *VEHICLE_PARAMETERS.values(),
     *IDENTIFY_PARAMETERS.values(), *ROS_PARAMETERS.values()],
    key=lambda s: list(GROUPS).index(s.group)))


def parameter_rows() -> List[ParamSpec]:
    """All parameters, grouped, in declaration order (the specs themselves)."""
    return list(ALL_PARAMETERS.values())


def validate_parameters(params: Mapping[str, Any], *, strict: bool = True) -> Dict[str, Any]:
    """Check a flat ``{name: value}`` parameter set as the node checks its parameters at
    start-up, and return it with each value in its canonical type (names left out keep their
    defaults; they are not added).

    The one check that the node (:class:`~tire_traction.estimator.node.TractionEstimator`,
    on the values it declared) and ``tire-traction estimate`` / ``map`` (on a params file's
    values, :func:`tire_traction.analysis.runscore.load_node_params`) share, so both accept
    and refuse the same files: every name known (:data:`ALL_PARAMETERS`); every value
    :func:`~tire_traction.config.spec.check_value`'s (type, range, choice, NaN; ``strict``:
    typed as ROS types a params file, the default); then each group's rules on the whole set:
    the model's combination (:func:`~tire_traction.config.validate`), the vehicle's
    (:func:`~tire_traction.config.validate_vehicle`), the identified parameter names
    (:func:`~tire_traction.config.identify_settings`).  Raises :class:`ParameterError`
    naming the (first) parameter at fault.
    """
    out: Dict[str, Any] = {}
    for name, value in params.items():
        spec = ALL_PARAMETERS.get(name)
        if spec is None:
            raise ParameterError(unknown_message(name, list(ALL_PARAMETERS)), name)
        out[name] = check_value(spec, value, strict=strict)
    validate({k: v for k, v in out.items() if k in PARAMETERS})
    validate_vehicle({k: v for k, v in out.items() if k in VEHICLE_PARAMETERS})
    identify_settings({k: v for k, v in out.items() if k in IDENTIFY_PARAMETERS})
    return out


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def _default(s: ParamSpec) -> str:
    if s.default is None:
        return f"unset (= `{s.inherits}`)" if s.inherits else "unset"
    if isinstance(s.default, bool):
        return "true" if s.default else "false"
    if isinstance(s.default, str):
        return f"`'{s.default}'`"
    if isinstance(s.default, tuple):
        return f"`{list(s.default)!r}`"
    return f"`{s.default:g}`" if isinstance(s.default, float) else f"`{s.default!r}`"


def _unit(s: ParamSpec) -> str:
    return "" if s.unit == "-" else s.unit


def markdown_tables() -> str:
    """docs/node.md's parameter section (one table per group)."""
    out = []
    for group, title in GROUPS.items():
        out.append(f"### {title}\n")
        out.append("| name | type | default | unit | range | change | description |")
        out.append("|---|---|---|---|---|---|---|")
        for s in ALL_PARAMETERS.values():
            if s.group != group:
                continue
            out.append(f"| `{s.name}` | {s.type} | {_cell(_default(s))} | {_cell(_unit(s))} | "
                       f"{_cell(s.range_text(unit=False))} | "
                       f"{'live' if s.live else 'restart'} | {_cell(s.description)} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"
