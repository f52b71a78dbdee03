"""Every parameter the node and the commands accept, in one list: the model's
(:data:`PARAMETERS`), the node's (:data:`NODE_PARAMETERS`), the vehicle's
(:data:`VEHICLE_PARAMETERS`) and the identification's and slip advice's
(:data:`IDENTIFY_PARAMETERS`).  ``tire-traction params`` prints it; docs/node.md's
parameter tables are generated from it (test/test_docs.py checks they are current).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

from .identify import IDENTIFY_PARAMETERS
from .node import NODE_PARAMETERS
from .parameters import PARAMETERS
from .vehicle import VEHICLE_PARAMETERS

__all__ = ["ParameterRow", "GROUPS", "parameter_rows", "markdown_tables"]

#: group -> heading of its table
GROUPS = {
    "model": "Model (soil, tyre, the paper's readings)",
    "node": "Node (topics, pairing, QoS, logging)",
    "vehicle": "Vehicle (tractor mode: docs/tractor.md)",
    "identify": "Soil identification and slip advice (docs/identification.md)",
}


@dataclass(frozen=True)
class ParameterRow:
    """One parameter as users see it."""

    name: str
    group: str
    type: str           #: double, integer, bool, string, string_array
    default: object     #: None: unset (inherits ``inherits``)
    unit: str
    range: str          #: allowed values, '' when any
    live: bool          #: may change while the node runs
    description: str
    inherits: str = ""


def _range(lo, hi, unit="", lo_inc=True, hi_inc=True) -> str:
    if lo is None and hi is None:
        return ""
    a = "[" if lo_inc and lo is not None else "("
    b = "]" if hi_inc and hi is not None else ")"
    return (f"{a}{'-inf' if lo is None else f'{lo:g}'}, "
            f"{'inf' if hi is None else f'{hi:g}'}{b}")


def parameter_rows() -> List[ParameterRow]:
    """All parameters, grouped, in declaration order."""
    rows = []
    for s in PARAMETERS.values():
        rng = ("one of " + ", ".join(s.choices) if s.choices else
               _range(s.min_value, s.max_value, s.unit, s.min_inclusive, s.max_inclusive))
        rows.append(ParameterRow(s.name, "model", "string" if s.type is str else "double",
                                 s.default, "" if s.unit == "-" else s.unit, rng, True,
                                 s.description))
    for name, (default, text, rng, read_only, choices) in NODE_PARAMETERS.items():
        typ = ("bool" if isinstance(default, bool) else "integer" if isinstance(default, int)
               else "double" if isinstance(default, float) else "string")
        unit = ""
        if text.endswith("]") and "[" in text:
            unit = text[text.rindex("[") + 1:-1]
            text = text[:text.rindex("[")].rstrip()
        r = "one of " + ", ".join(choices) if choices else (_range(*rng) if rng else "")
        rows.append(ParameterRow(name, "node", typ, default, "" if unit == "-" else unit, r,
                                 not read_only, text))
    for s in VEHICLE_PARAMETERS.values():
        r = ("one of " + ", ".join(s.choices) if s.choices else
             _range(s.min_value, s.max_value, s.unit, s.min_inclusive, s.max_inclusive))
        rows.append(ParameterRow(s.name, "vehicle", s.type, s.default,
                                 "" if s.unit == "-" else s.unit, r, not s.read_only,
                                 s.description, s.inherits or ""))
    for s in IDENTIFY_PARAMETERS.values():
        typ = {bool: "bool", float: "double", list: "string_array", int: "integer",
               str: "string"}[s.type]
        r = _range(*s.range) if s.range else ""
        default = list(s.default) if s.type is list else s.default
        rows.append(ParameterRow(s.name, "identify", typ, default,
                                 "" if s.unit == "-" else s.unit, r, not s.read_only,
                                 s.description))
    return rows


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def _default(r: ParameterRow) -> str:
    if r.default is None:
        return f"unset (= `{r.inherits}`)" if r.inherits else "unset"
    if isinstance(r.default, bool):
        return "true" if r.default else "false"
    if isinstance(r.default, str):
        return f"`'{r.default}'`"
    return f"`{r.default!r}`" if not isinstance(r.default, float) else f"`{r.default:g}`"


def markdown_tables() -> str:
    """docs/node.md's parameter section (one table per group)."""
    out = []
    rows = parameter_rows()
    for group, title in GROUPS.items():
        out.append(f"### {title}\n")
        out.append("| name | type | default | unit | range | change | description |")
        out.append("|---|---|---|---|---|---|---|")
        for r in rows:
            if r.group != group:
                continue
            out.append(f"| `{r.name}` | {r.type} | {_cell(_default(r))} | {_cell(r.unit)} | "
                       f"{_cell(r.range)} | {'live' if r.live else 'restart'} | "
                       f"{_cell(r.description)} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"
