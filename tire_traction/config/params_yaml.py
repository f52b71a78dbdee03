"""Reading a ROS 2 params YAML file: the text, its sections, the line of every key.

Light on purpose (PyYAML and the standard library only): the estimator node checks its
``--params-file`` arguments with it before it subscribes, before the parameter tables and
the model are imported.  Every reader of params files (the node, ``tire-traction model``,
``replay``, ``estimate``, ``calibrate``) goes through :func:`read_params_yaml`: unreadable or
non-UTF-8 files, malformed YAML, duplicate keys and a top level that is not a mapping raise
:class:`~tire_traction.errors.ParameterError` naming the file and the line.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, List, Mapping

from ..errors import ParameterError

__all__ = ["read_params_yaml", "key_lines", "section_matches", "node_sections",
           "require_node_section", "check_names_once", "parameter_line"]


#: plain scalars that are numbers as rcl's params parser reads them (strtol / strtod): an
#: integer (decimal, 0x hex, 0 octal) or a float, with or without a point (``1e3``), and the
#: YAML infinities and NaN; not YAML 1.1's ``1_000`` or sexagesimal ``1:30`` (strings to rcl)
_INT = r"^[-+]?(?:0x[0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)$"
_FLOAT = (r"^(?:[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
          r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")


def _loader():
    """A SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last) and
    types numbers as rcl does (:data:`_INT`, :data:`_FLOAT`), so a params file's values are
    the node's."""
    import re

    import yaml

    number_tags = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")

    class _Loader(yaml.SafeLoader):
        yaml_implicit_resolvers = {
            ch: [(tag, rx) for tag, rx in rs if tag not in number_tags]
            for ch, rs in yaml.SafeLoader.yaml_implicit_resolvers.items()}

        def construct_mapping(self, node, deep=False):
            seen = {}
            for knode, _vnode in node.value:
                key = self.construct_object(knode, deep=True)
                try:
                    first = seen.setdefault(key, knode.start_mark.line + 1)
                except TypeError:           # an unhashable key: PyYAML's own error
                    break
                if first != knode.start_mark.line + 1:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first on line {first})",
                        knode.start_mark)
            return super().construct_mapping(node, deep)
    for tag, rx, first in ((number_tags[0], _INT, "-+0123456789"),
                           (number_tags[1], _FLOAT, "-+0123456789.")):
        _Loader.add_implicit_resolver(tag, re.compile(rx), list(first))
    return _Loader


def read_params_yaml(path: str | Path):
    """Read a params YAML file: ``(data, composed document)``; :class:`ParameterError`
    naming the file (and the line) when it is unreadable, not UTF-8, malformed, has a key
    twice in one mapping or is not a mapping."""
    import yaml

    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"cannot read params file {path}: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ParameterError(f"params file {path} line {line}: not UTF-8 text (byte "
                             f"0x{raw[exc.start]:02x} at offset {exc.start})") from None
    try:
        doc = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.load(text, Loader=_loader())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if not problem.startswith("duplicate key"):
            problem = f"malformed YAML: {problem}"
        raise ParameterError(f"params file {path}{where}: {problem}") from None
    if not isinstance(data, dict):
        raise ParameterError(
            f"params file {path}: expected '/**: ros__parameters: ...' at the top level")
    return data, doc


def key_lines(node, prefix=()) -> dict[tuple, int]:
    """Map key paths of a composed YAML document to 1-based line numbers (dotted keys under
    ``ros__parameters`` split into their parts)."""
    import yaml

    out: dict[tuple, int] = {}
    if isinstance(node, yaml.MappingNode):
        for knode, vnode in node.value:
            key = knode.value
            parts = tuple(str(key).split(".")) if prefix[-1:] == ("ros__parameters",) or (
                len(prefix) > 2) else (str(key),)
            path = prefix + parts
            out[path] = knode.start_mark.line + 1
            if len(parts) > 1:
                out[prefix + (str(key),)] = knode.start_mark.line + 1
            out.update(key_lines(vnode, path))
    return out


def _match(pattern: List[str], name: List[str]) -> bool:
    if not pattern:
        return not name
    head, rest = pattern[0], pattern[1:]
    if head == "**":
        return any(_match(rest, name[i:]) for i in range(len(name) + 1))
    return bool(name) and (head == "*" or head == name[0]) and _match(rest, name[1:])


def section_matches(section: Any, fqn: str) -> bool:
    """Whether a params file's top-level key applies to the node ``fqn`` (``/ns/name``), as
    rcl reads it: a key without a leading ``/`` is in the root namespace, ``*`` is one name
    part, ``**`` any number of parts (``/**`` matches every node)."""
    key = str(section)
    key = key if key.startswith("/") else "/" + key
    return _match(key.strip("/").split("/"), fqn.strip("/").split("/"))


def node_sections(data: dict, fqn: str) -> List[Any]:
    """The top-level keys of ``data`` that apply to node ``fqn``: the wildcard ones first,
    then the node's own (whose values win), each group in file order."""
    hits = [k for k in data if section_matches(k, fqn)]
    return [k for k in hits if "*" in str(k)] + [k for k in hits if "*" not in str(k)]


def require_node_section(path: str | Path, data: dict, fqn: str,
                         node_names: Iterable[str] = ()) -> List[Any]:
    """:func:`node_sections`, or :class:`ParameterError` naming the file, the node and the
    sections the file has when none applies (rcl would silently ignore the file)."""
    hits = node_sections(data, fqn)
    if not hits:
        names = [n for n in node_names if n]
        want = " and no " + " or ".join(repr(n) for n in names) + " section" if names else \
            f" and no section for node {fqn}"
        raise ParameterError(f"params file {path}: no '/**' section{want} "
                             f"(found: {', '.join(map(str, data)) or 'none'})")
    return hits


def check_names_once(path, section, params: Mapping[str, Any], lines) -> None:
    """``soil.k: 1`` beside ``soil: {k: 2}`` in the ``ros__parameters`` of ``section``
    names one parameter twice: :class:`ParameterError` naming it and its lines (rcl would
    take one of them silently).  ``lines`` is :func:`key_lines` of the document."""
    seen: dict[str, str] = {}

    def walk(tree, prefix, raw_prefix):
        for key, value in tree.items():
            name = f"{prefix}{key}"
            raw = raw_prefix + (str(key),)
            if isinstance(value, Mapping):
                walk(value, name + ".", raw)
                continue
            line = lines.get((section, "ros__parameters", *raw), "?")
            if name in seen:
                raise ParameterError(f"params file {path} line {line}: parameter {name!r} "
                                     f"given twice (also on line {seen[name]})", name)
            seen[name] = line
    walk(params, "", ())


def parameter_line(path: str | Path, name: str, fqn: str):
    """The line of parameter ``name`` (dotted or nested) in params file ``path`` where it
    applies to node ``fqn`` (``/ns/name``): its last setting in the sections that apply, as
    rcl takes them (:func:`node_sections`); None when it is not set there or the file cannot
    be read."""
    try:
        data, doc = read_params_yaml(path)
    except ParameterError:
        return None
    lines = key_lines(doc)
    found = None
    for section in node_sections(data, fqn):
        line = (lines.get((section, "ros__parameters", *name.split(".")))
                or lines.get((section, "ros__parameters", name)))
        if line is not None:
            found = line
    return found
