"""ROS 2 params YAML files: the same file for the node and for every command.

::

    /**:
      ros__parameters:
        soil:
          k: 55.0          # nested keys ...
        tyre.load_kn: 11.75  # ... or dotted keys, both accepted

Unknown names, malformed YAML and unreadable files raise
:class:`~tire_traction.errors.ParameterError` naming the file and the line.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ..errors import ParameterError
from .identify import IDENTIFY_PARAMETERS
from .node import NODE_NAME, NODE_PARAMETERS, ROS_PARAMETERS
from .parameters import PARAMETERS, unknown_message
from .params_yaml import (check_names_once, key_lines, parameter_line, read_params_yaml,
                          require_node_section)
from .vehicle import VEHICLE_PARAMETERS

__all__ = ["flatten", "load_params_file", "model_parameters_from_file", "read_params_yaml",
           "ROS_STANDARD_PARAMETERS", "vehicle_parameters_from_file", "NODE_FILE_NAMES",
           "identify_parameters_from_file", "node_parameters_from_file",
           "checked_file_values"]

#: parameters every rclpy node has (accepted in a node params file)
ROS_STANDARD_PARAMETERS = tuple(ROS_PARAMETERS)
#: the non-model names a node params file may hold (node, vehicle and ROS-standard ones)
NODE_FILE_NAMES = frozenset(NODE_PARAMETERS) | frozenset(VEHICLE_PARAMETERS) | frozenset(
    ROS_STANDARD_PARAMETERS) | frozenset(IDENTIFY_PARAMETERS)


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> dotted names, as ROS 2 does for params YAML."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def load_params_file(path: str | Path, node_name: str | None = None, *,
                     known: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Read a ROS 2 params YAML file and return the flat ``{name: value}`` it sets.

    Takes the ``/**`` section and, when ``node_name`` is given, that node's section (its
    values win).  Names outside :data:`PARAMETERS` and ``known`` (extra names a caller
    accepts, such as the node's topic parameters) are an error naming the parameter and the
    line; a malformed file is an error naming the line.  Values are not range-checked here:
    pass the result to :func:`validate`.
    """
    path = Path(path)
    data, doc = read_params_yaml(path)
    lines = key_lines(doc)
    fqn = f"/{node_name}" if node_name else "/**"
    sections = ([k for k in data if str(k) == "/**"] if node_name is None else
                require_node_section(path, data, fqn, (node_name,)))
    found: dict[str, Any] = {}
    if not sections:
        raise ParameterError(f"params file {path}: no '/**' section "
                             f"(found: {', '.join(map(str, data))})")
    for section in sections:
        body = data[section]
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParameterError(
                f"params file {path} line {lines.get((section,), '?')}: section {section!r} "
                f"has no 'ros__parameters'")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ParameterError(
                f"params file {path} line {lines.get((section, 'ros__parameters'), '?')}: "
                f"'ros__parameters' of section {section!r} is not a mapping")
        flat = flatten(params)
        check_names_once(path, section, params, lines)
        for name, value in flat.items():
            if name not in PARAMETERS and (known is None or name not in known):
                line = lines.get((section, "ros__parameters", *name.split(".")), None)
                if line is None:
                    line = lines.get((section, "ros__parameters", name), "?")
                raise ParameterError(
                    f"params file {path} line {line}: "
                    f"{unknown_message(name, list(PARAMETERS) + list(known or ()))}", name)
            found[name] = value
    return found


def node_parameters_from_file(path: str | Path) -> dict[str, Any]:
    """Every parameter a node params file sets, checked as the node checks them at start-up
    (:func:`tire_traction.config.catalog.validate_parameters`: names, ROS types, ranges,
    choices, each group's rules), in their canonical types.  The refusal is one
    :class:`ParameterError` naming the parameter and, as the node's does, where its value is
    (``(params file F line N)``).  ``tire-traction estimate`` and ``map`` read their
    ``--params`` with it."""
    return _node_check(path, load_params_file(path, NODE_NAME, known=NODE_FILE_NAMES))


def _node_check(path: str | Path, found: dict[str, Any]) -> dict[str, Any]:
    """``found`` (the values of params file ``path``) checked as the node checks them, in
    their canonical types; the refusal with the file and line."""
    from .catalog import validate_parameters
    try:
        return validate_parameters(dict(found))
    except ParameterError as exc:
        line = parameter_line(path, exc.name, f"/{NODE_NAME}") if exc.name else None
        where = f" (params file {path} line {line})" if line is not None else ""
        raise ParameterError(f"{exc}{where}", exc.name) from None


def checked_file_values(path: str | Path) -> dict[str, Any]:
    """Every value a params file sets, as written (the readers below keep their types), once
    the whole file passed the node's check (:func:`node_parameters_from_file`): what every
    command's ``--params`` reader starts from.  The file is read once."""
    found = load_params_file(path, NODE_NAME, known=NODE_FILE_NAMES)
    _node_check(path, found)
    return found


def model_parameters_from_file(path: str | Path) -> dict[str, Any]:
    """The model parameters a params file sets -- the file may be the node's own
    (``config/u650_sandy_loam.yaml``): its node-only names (topics, ``log_dir``,
    ``use_sim_time``, ...) and the vehicle parameters (``vehicle.*``, ``axle.*``:
    :func:`vehicle_parameters_from_file`) are accepted and left out, any other name is an
    error naming it and its line.  The whole file is checked as the node checks it
    (:func:`node_parameters_from_file`), so a file the node refuses is refused here too.
    Used by ``tire-traction model|replay|calibrate --params``."""
    return {k: v for k, v in checked_file_values(path).items() if k in PARAMETERS}


def vehicle_parameters_from_file(path: str | Path) -> dict[str, Any]:
    """The vehicle parameters (``vehicle.*``, ``axle.*``; :mod:`.vehicle`) a params file
    sets, as written, once the file passed the node's check (pass them to
    ``validate_vehicle``); the file is checked as by :func:`model_parameters_from_file`."""
    return {k: v for k, v in checked_file_values(path).items() if k in VEHICLE_PARAMETERS}


def identify_parameters_from_file(path: str | Path) -> dict[str, Any]:
    """The ``identify.*`` / ``advice.*`` values (:mod:`.identify`) a params file sets, as
    written, once the file passed the node's check (pass them to ``identify_settings``);
    the file is checked as by :func:`model_parameters_from_file`."""
    return {k: v for k, v in checked_file_values(path).items() if k in IDENTIFY_PARAMETERS}
