"""One parameter specification for every parameter: :class:`ParamSpec`.

Every parameter the node and the commands accept -- the model's (``soil.*``, ``tyre.*``,
``model.*``), the node's (topics, pairing, QoS, logging), the vehicle's (``vehicle.*``,
``axle.*``), the identification's, the slip advice's and the field map's -- is one
:class:`ParamSpec`: name, type, default, unit, range (each end inclusive or exclusive),
choices, whether it can change while the node runs, its group and its description.  From the
specs come the node's declarations and descriptors, the checks of a value
(:func:`check_value`: type, range, choice, NaN), the text of an allowed range
(:func:`range_text`), ``tire-traction params`` and docs/node.md's parameter tables
(:mod:`tire_traction.config.catalog`).

Light on purpose (the standard library only; a NamedTuple, not a dataclass: no
``dataclasses``/``inspect`` import): the node imports it before it subscribes.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, NamedTuple, Optional

from ..errors import ParameterError

__all__ = ["ParamSpec", "TYPES", "GROUPS", "check_value", "range_text", "spec_table"]

#: the parameter types (the ROS parameter types they are declared as)
TYPES = ("double", "integer", "bool", "string", "string_array")
#: group -> the heading of its table (docs/node.md, ``tire-traction params --group``)
GROUPS = {
    "model": "Model (soil, tyre, the paper's readings)",
    "node": "Node (topics, pairing, QoS, logging)",
    "vehicle": "Vehicle (tractor mode: docs/tractor.md)",
    "axle": "Axles (tractor mode: docs/tractor.md)",
    "identify": "Soil identification (docs/identification.md)",
    "advice": "Slip advice (docs/identification.md)",
    "map": "Field map (tire-traction map: docs/field.md)",
    "ros": "ROS (rclpy declares these on every node)",
}
_PY_TYPES = {"double": float, "integer": int, "bool": bool, "string": str,
             "string_array": tuple}


class ParamSpec(NamedTuple):
    """One parameter (immutable; build tables with :func:`spec_table`, which checks it).

    ``type`` is one of :data:`TYPES`.  ``default`` ``None`` means *unset* (the parameter
    inherits ``inherits`` then; the node declares it by type, without a value).  ``unit`` is
    the unit of the name ('-' for a dimensionless number, '' for none).  ``min_value`` /
    ``max_value`` are ``None`` when open; ``min_inclusive`` / ``max_inclusive`` say whether the
    bound itself is allowed (the node's ROS descriptor range is the closed hull; the strict
    ends are :func:`check_value`'s).  ``live``: may change while the node runs (else the node
    declares it read-only).  ``items`` names what a string array holds (its refusals say
    it); ``comma_list``: a string is taken as a comma-separated list (the node converts it).
    """

    name: str
    type: str
    default: Any
    unit: str = ""
    description: str = ""
    min_value: Optional[float] = None
    max_value: Optional[float] = None
    min_inclusive: bool = True
    max_inclusive: bool = True
    choices: tuple = ()
    live: bool = True
    group: str = ""
    inherits: Optional[str] = None
    items: str = "strings"
    comma_list: bool = False

    @property
    def read_only(self) -> bool:
        """Not :attr:`live`: the node declares it read-only (a change needs a restart)."""
        return not self.live

    @property
    def py_type(self) -> type:
        """The Python type of a checked value (a string array is a tuple)."""
        return _PY_TYPES[self.type]

    @property
    def bounded(self) -> bool:
        """Whether a number has a lower or an upper bound."""
        return self.min_value is not None or self.max_value is not None

    def range_text(self, unit: bool = True) -> str:
        """:func:`range_text` of this parameter."""
        return range_text(self, unit)

    def default_value(self):
        """The default as a fresh value (a list for a string array, as ROS holds it)."""
        return list(self.default) if self.type == "string_array" and self.default is not None \
            else self.default


def _num(x) -> str:
    return f"{x:g}"


def range_text(spec: ParamSpec, unit: bool = True) -> str:
    """What ``spec`` allows, as the refusals and the tables print it: ``one of 'a', 'b'``
    for choices; ``(0, 20] m`` for a bounded number (``[`` / ``]`` inclusive, ``(`` / ``)``
    exclusive, ``-inf`` / ``inf`` for an open end; the unit unless ``unit`` is false); ''
    otherwise."""
    if spec.choices:
        return "one of " + ", ".join(repr(c) for c in spec.choices)
    if not spec.bounded:
        return ""
    lo = "-inf" if spec.min_value is None else _num(spec.min_value)
    hi = "inf" if spec.max_value is None else _num(spec.max_value)
    lb = "[" if spec.min_inclusive and spec.min_value is not None else "("
    rb = "]" if spec.max_inclusive and spec.max_value is not None else ")"
    text = f"{lb}{lo}, {hi}{rb}"
    return f"{text} {spec.unit}".rstrip() if unit else text


def _refuse(spec: ParamSpec, message: str):
    raise ParameterError(f"parameter {spec.name}{message}", spec.name)


def _string_list(spec: ParamSpec, value, strict: bool) -> tuple:
    if isinstance(value, str) and (spec.comma_list or not strict):
        items = value.split(",")
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        _refuse(spec, f" = {value!r} must be a list of {spec.items}")
    if not all(isinstance(v, str) for v in items):
        _refuse(spec, f" = {list(items)!r} must be a list of {spec.items}")
    out = tuple(v for v in (v.strip() for v in items) if v)
    seen = set()
    for v in out:
        if v in seen:
            _refuse(spec, f": {v!r} is listed twice in {', '.join(out)}")
        seen.add(v)
    return out


def check_value(spec: ParamSpec, value, *, strict: bool = False):
    """``value`` checked against ``spec``, returned in its canonical type (float, int, bool,
    str, tuple of str; ``None`` for an unset parameter whose default is unset).

    Refused with a one-line :class:`ParameterError` naming the parameter, the value and what
    is allowed: a wrong type, NaN or infinity, a number outside the range (each end as
    inclusive or exclusive as the spec says), a string outside the choices, a string array
    naming one item twice.  An integer is taken for a double.

    ``strict``: the value is typed as ROS types a params file's value (the node's view): an
    integer parameter takes no float (not even ``4.0``) and a string array no string unless
    its spec says ``comma_list``.  Otherwise (Python callers) ``4.0`` is the integer 4 and
    ``'a, b'`` the list ``('a', 'b')``.
    """
    t = spec.type
    if value is None and spec.default is None:
        return None
    if t == "bool":
        if not isinstance(value, bool):
            _refuse(spec, f" = {value!r} must be true or false")
        return value
    if t == "string":
        if not isinstance(value, str):
            _refuse(spec, f" = {value!r} is not allowed: {range_text(spec)}" if spec.choices
                    else f" = {value!r} must be a string")
        if spec.choices and value not in spec.choices:
            _refuse(spec, f" = {value!r} is not allowed: {range_text(spec)}")
        return value
    if t == "string_array":
        return _string_list(spec, value, strict)
    rng = range_text(spec)
    where = f" in {rng}" if rng else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _refuse(spec, f" = {value!r} must be {'an integer' if t == 'integer' else 'a number'}"
                f"{where}")
    if t == "integer":
        if isinstance(value, float) and (strict or not value.is_integer()):
            _refuse(spec, f" = {value!r} must be an integer{where}")
        v = int(value)
    else:
        v = float(value)
        if not math.isfinite(v):
            _refuse(spec, f" = {v} must be finite{',' if rng else ''}{where}")
    lo, hi = spec.min_value, spec.max_value
    if (lo is not None and (v < lo or (v == lo and not spec.min_inclusive))) or (
            hi is not None and (v > hi or (v == hi and not spec.max_inclusive))):
        _refuse(spec, f" = {v:g} is out of range: allowed {rng}")
    return v


def spec_table(specs: Iterable[ParamSpec]) -> dict:
    """``{name: spec}`` in the given order; a name given twice, a type not in :data:`TYPES`
    or a group not in :data:`GROUPS` is a ValueError."""
    out: dict = {}
    for s in specs:
        if s.name in out:
            raise ValueError(f"parameter {s.name} specified twice")
        if s.type not in TYPES:
            raise ValueError(f"{s.name}: type {s.type!r} is not one of {TYPES}")
        if s.group not in GROUPS:
            raise ValueError(f"{s.name}: group {s.group!r} is not one of {list(GROUPS)}")
        out[s.name] = s
    return out
