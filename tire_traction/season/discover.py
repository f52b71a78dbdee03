"""Finding a season's bags under some paths, in a stable order, with what identifies them
(their files, sizes and modification times) and their labels (field, tractor, day).

A bag is a rosbag2 directory (one with ``metadata.yaml``) or a bare ``.mcap`` / ``.db3``
file.  Under a directory that is not a bag the search goes down every sub-directory (hidden
ones, whose name starts with ``.``, skipped); a directory without ``metadata.yaml`` holding
``.mcap`` / ``.db3`` files gives one bag per file.  The order is that of the bags' absolute
paths (``sorted``), each bag once, whatever the order and overlap of the paths given.

Labels come from metadata.yaml's ``custom_data`` (``ros2 bag record --custom-data
field=north --custom-data tractor=u650``; the MCAP ``rosbag2`` metadata record of a bare
``.mcap`` holds the same): ``field``, ``tractor`` and ``day`` (any text; runs are ordered by
it within a field in the report).  A bag without them gets ``""`` (shown as "(none)").
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Tuple

__all__ = ["BAG_SUFFIXES", "BagEntry", "discover", "bag_files", "bag_labels"]

#: the storage files taken as bags by themselves
BAG_SUFFIXES = (".mcap", ".db3")
LABELS = ("field", "tractor", "day")


@dataclass(frozen=True)
class BagEntry:
    """One bag of the season."""

    path: str                                  #: absolute path of the directory or file
    files: Tuple[Tuple[str, int, int], ...]    #: (name, size [bytes], mtime [ns]) sorted
    labels: Dict[str, str] = field(default_factory=dict)   #: field, tractor, day

    @property
    def field(self) -> str:
        return self.labels.get("field", "")

    @property
    def tractor(self) -> str:
        return self.labels.get("tractor", "")

    @property
    def day(self) -> str:
        return self.labels.get("day", "")


def _is_bag_dir(p: Path) -> bool:
    return (p / "metadata.yaml").is_file()


def _walk(p: Path, skip: Optional[Path], out: List[Path]) -> None:
    if skip is not None and p.resolve() == skip:
        return
    if _is_bag_dir(p):
        out.append(p)
        return
    try:
        entries = sorted(os.scandir(p), key=lambda e: e.name)
    except OSError:
        return
    for e in entries:
        if e.name.startswith("."):
            continue
        q = Path(e.path)
        if e.is_dir():
            _walk(q, skip, out)
        elif e.is_file() and q.suffix in BAG_SUFFIXES:
            out.append(q)


def bag_files(path) -> Tuple[Tuple[str, int, int], ...]:
    """(name, size [bytes], mtime [ns]) of every regular file of the bag, sorted by name
    (a directory: its files, not its sub-directories; a file: itself)."""
    p = Path(path)
    if p.is_dir():
        files = [Path(e.path) for e in os.scandir(p) if e.is_file()]
    else:
        files = [p]
    out = []
    for f in sorted(files, key=lambda x: x.name):
        st = f.stat()
        out.append((f.name, int(st.st_size), int(st.st_mtime_ns)))
    return tuple(out)


def _custom_of(meta) -> Dict[str, str]:
    info = (meta or {}).get("rosbag2_bagfile_information", meta) if isinstance(meta, dict) \
        else {}
    custom = info.get("custom_data") if isinstance(info, dict) else None
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def bag_labels(path) -> Dict[str, str]:
    """``field``, ``tractor`` and ``day`` of a bag's ``custom_data`` (absent: not in the
    result; an unreadable metadata: none)."""
    import yaml
    p = Path(path)
    custom: Dict[str, str] = {}
    try:
        if p.is_dir():
            custom = _custom_of(yaml.safe_load((p / "metadata.yaml").read_text()))
        elif p.suffix == ".mcap":
            from mcap.reader import make_reader
            with open(p, "rb") as fh:
                for rec in make_reader(fh).iter_metadata():
                    if rec.name == "rosbag2" and "serialized_metadata" in rec.metadata:
                        custom = _custom_of(yaml.safe_load(rec.metadata["serialized_metadata"]))
    except Exception:      # labels are optional: a damaged bag is still scored (and fails)
        custom = {}
    return {k: custom[k] for k in LABELS if k in custom}


def discover(paths: Iterable, skip=None) -> List[BagEntry]:
    """Every bag under ``paths`` (directories or bag files), in the order of their absolute
    paths, each once; ``skip``: a directory not to search (the season's output).  Raises
    FileNotFoundError naming a path that does not exist."""
    found: List[Path] = []
    skip_p = Path(skip).resolve() if skip is not None else None
    for raw in paths:
        p = Path(raw)
        if not p.exists():
            raise FileNotFoundError(f"{raw}: no such file or directory")
        if not p.is_dir():          # a bag file named on the command line, whatever its name
            found.append(p)
        else:
            _walk(p, skip_p, found)
    seen = {}
    for p in found:
        a = os.path.abspath(p)
        seen.setdefault(a, p)
    out = []
    for a in sorted(seen):
        try:
            files = bag_files(a)
        except OSError:
            files = ()
        out.append(BagEntry(a, files, bag_labels(a)))
    return out
