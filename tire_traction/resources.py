"""Where the package's data files are: the bundled bags and the example params files.

Looked up, in order: the source tree (a checkout or an editable install), the ament index
(``share/tire_traction`` of a colcon install, found through ``AMENT_PREFIX_PATH``), and the
install prefixes of a pip install (``sys.prefix``, ``site.USER_BASE``: setup.py installs the
data files to ``<prefix>/share/tire_traction``).
"""
from __future__ import annotations

import os
import site
import sys
from pathlib import Path
from typing import List, Optional

__all__ = ["share_dirs", "bag_path", "config_path", "PACKAGE"]

PACKAGE = "tire_traction"
_SOURCE = Path(__file__).resolve().parents[1]


def share_dirs() -> List[Path]:
    """Candidate data directories, most specific first (existing ones only)."""
    out: List[Path] = []
    if (_SOURCE / "package.xml").is_file() and (_SOURCE / "bags").is_dir():
        out.append(_SOURCE)
    try:
        from ament_index_python.packages import get_package_share_directory
        out.append(Path(get_package_share_directory(PACKAGE)))
    except Exception:  # no ament index, or the package is not in it
        pass
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            out.append(Path(prefix) / "share" / PACKAGE)
    for prefix in (sys.prefix, getattr(site, "USER_BASE", None) or ""):
        if prefix:
            out.append(Path(prefix) / "share" / PACKAGE)
    seen, uniq = set(), []
    for p in out:
        if p.is_dir() and p.resolve() not in seen:
            seen.add(p.resolve())
            uniq.append(p)
    return uniq


def _find(*parts: str) -> Optional[Path]:
    for d in share_dirs():
        p = d.joinpath(*parts)
        if p.exists():
            return p
    return None


def bag_path(name: str = "plowing_u650") -> Path:
    """The bundled bag ``name`` (a rosbag2 directory); FileNotFoundError naming where it was
    looked for."""
    p = _find("bags", name)
    if p is None:
        where = ", ".join(str(d / "bags") for d in share_dirs()) or "no data directory found"
        raise FileNotFoundError(f"bundled bag {name!r} not found (looked in: {where})")
    return p


def config_path(name: str = "u650_sandy_loam.yaml") -> Path:
    """A bundled params file (``config/NAME``)."""
    p = _find("config", name)
    if p is None:
        raise FileNotFoundError(f"bundled params file {name!r} not found")
    return p
