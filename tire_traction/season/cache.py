"""The per-bag result cache of a season: ``DIR/cache/<key>.json``, one file per bag and
set-up, written atomically (a temporary name in the same directory, then ``os.replace``),
so an interrupted season (Ctrl-C, a killed worker, a power cut) loses no finished result
and never leaves a half-written one.

The key (:func:`cache_key`) is the sha256 of: the bag's path, its files with their sizes
and modification times [ns], the parameter file's content (sha256), the model kinds, the
calibrated kind, the run options, whether maps are made, the package version, the versions
of the season, replay and calibrate documents and the cache format.  Anything else that
changes a result changes one of these (a new package version for new code).  A failure is
cached only when it is the bag's own (damaged, wrong topics): a worker that died, or an
internal error, is tried again by the next call.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Optional

from .. import __version__

__all__ = ["CACHE_FORMAT", "cache_key", "ResultCache", "write_atomic"]

CACHE_FORMAT = 2


def cache_key(entry, task) -> str:
    """The cache key (hex) of ``task`` (a :class:`~.work.BagTask`) on the bag ``entry``
    (a :class:`~.discover.BagEntry`)."""
    from ..schemas import version
    ident = {"format": CACHE_FORMAT, "version": __version__,
             "documents": [version(n) for n in ("season", "replay", "calibrate")],
             "bag": entry.path,
             "files": [list(f) for f in entry.files],
             "params": task.params_digest, "models": list(task.models),
             "calibrate": task.calibrate, "options": sorted(task.options.items()),
             "given": sorted(task.given), "map": task.field_map}
    text = json.dumps(ident, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def write_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory and
    ``os.replace`` (readers see the old file or the new one, never a part)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


class ResultCache:
    """``DIR/cache``: :meth:`get` a finished result by key, :meth:`put` one."""

    def __init__(self, out_dir):
        self.dir = Path(out_dir) / "cache"

    def _path(self, key: str) -> Path:
        return self.dir / f"{key}.json"

    def get(self, key: str) -> Optional[dict]:
        """The cached result, or None (absent, or unreadable: computed again)."""
        try:
            doc = json.loads(self._path(key).read_text())
        except (OSError, ValueError):
            return None
        return doc if isinstance(doc, dict) and doc.get("key") == key else None

    def put(self, key: str, result: dict) -> bool:
        """Store ``result`` under ``key`` unless it is a transient failure; True if stored."""
        if result.get("transient"):
            return False
        self.dir.mkdir(parents=True, exist_ok=True)
        write_atomic(self._path(key), json.dumps({**result, "key": key}, allow_nan=False))
        return True
