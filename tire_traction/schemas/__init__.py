"""The JSON Schemas (draft 2020-12) of the documents the commands write (docs/json.md).

One schema per document, ``tire_traction/schemas/<name>.schema.json``, shipped as package
data: ``model`` (``tire-traction model --json``), ``replay``, ``calibrate``,
``calibrate_online`` (``calibrate --online --json``), ``estimate`` and those the other
commands add.  Every document carries a top-level integer ``schema_version``, the
``const`` of its schema's ``schema_version`` property; :func:`version` reads it from the
schema, so the schema file is the one place a version is written.

    from tire_traction import schemas
    schemas.validate(doc, "replay")      # raises SchemaError naming the first fault

A schema may embed another document by a relative ``$ref`` to its schema file
(``{"$ref": "replay.schema.json"}``); :func:`validate` resolves it among the bundled ones.

:func:`validate` needs the ``jsonschema`` package, 4.18 or later (``pip install
tire_traction[schemas]``); :func:`load`, :func:`names` and :func:`version` need only the
standard library.
"""
from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any, Dict, Tuple

from ..errors import TireTractionError

__all__ = ["SchemaError", "names", "load", "version", "stamp", "validate", "errors"]

_SUFFIX = ".schema.json"


class SchemaError(TireTractionError, ValueError):
    """A document that does not match its schema, or an unknown schema name."""


def names() -> Tuple[str, ...]:
    """The names of the bundled schemas, sorted (``("calibrate", ..., "replay")``)."""
    found = (p.name for p in resources.files(__name__).iterdir())
    return tuple(sorted(n[:-len(_SUFFIX)] for n in found if n.endswith(_SUFFIX)))


@lru_cache(maxsize=None)
def _text(name: str) -> str:
    if name not in names():
        raise SchemaError(f"no schema {name!r}: the schemas are {', '.join(names())}", name)
    return resources.files(__name__).joinpath(name + _SUFFIX).read_text(encoding="utf-8")


def load(name: str) -> Dict[str, Any]:
    """The schema ``name`` as a dict (a fresh copy: the caller may change it)."""
    return json.loads(_text(name))


def version(name: str) -> int:
    """The current ``schema_version`` of document ``name`` (the schema's ``const``)."""
    return int(load(name)["properties"]["schema_version"]["const"])


def stamp(name: str, body: dict) -> dict:
    """``body`` as document ``name``: ``{"schema_version": version(name), **body}`` (the
    version first; a ``schema_version`` in ``body`` is replaced)."""
    return {"schema_version": version(name),
            **{k: v for k, v in body.items() if k != "schema_version"}}


@lru_cache(maxsize=None)
def _validator(name: str):
    """The validator of ``name``, with every bundled schema registered under its ``$id``: a
    document that embeds another (``season`` its runs' ``replay`` documents) refers to its
    schema by a relative ``$ref`` (``"replay.schema.json"``), resolved offline."""
    from jsonschema import Draft202012Validator
    schema = load(name)
    Draft202012Validator.check_schema(schema)
    bundled = {s["$id"]: s for s in map(load, names()) if "$id" in s}
    try:                          # with jsonschema >= 4.18
        from referencing import Registry, Resource
    except ImportError:
        raise SchemaError("tire_traction.schemas.validate needs jsonschema >= 4.18 (pip "
                          "install 'jsonschema>=4.18'; it brings referencing)") from None
    registry = Registry().with_resources(
        (uri, Resource.from_contents(s)) for uri, s in bundled.items())
    return Draft202012Validator(schema, registry=registry)


def errors(document: Any, name: str) -> list:
    """Every fault of ``document`` against schema ``name``, one line each (empty: valid),
    in the order of their place in the document."""
    found = sorted(_validator(name).iter_errors(document), key=lambda e: list(map(str, e.path)))
    return [f"{'/'.join(map(str, e.absolute_path)) or '(top level)'}: {e.message}"
            for e in found]


def validate(document: Any, name: str) -> None:
    """Raise :class:`SchemaError` (naming the place and the fault) unless ``document``
    matches schema ``name``; the first of :func:`errors` is in the message, their count too."""
    found = errors(document, name)
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise SchemaError(f"{name} document: {found[0]}{more}", name)
