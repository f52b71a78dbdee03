"""Writing a :class:`~tire_traction.field.fieldmap.FieldMap`: ``map.geojson`` (RFC 7946),
``map.png`` (cells coloured by the first map parameter, the track, a scale bar, a colour
bar) and ``map.mcap`` (two ``foxglove.GeoJSON`` channels, JSON encoding with a jsonschema
schema: ``/field_map`` the cells, ``/field_track`` the track; Foxglove's Map panel shows
both).

:func:`write_files` writes the three files to the paths it is given (the command line's
``Outputs`` gives temporary names it moves into place itself); :func:`write_outputs` (what
``FieldMap.write`` calls) puts them in a directory, each written to a temporary name there
and moved into place when complete, nothing existing replaced without ``force``."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import List

import numpy as np

from ..errors import FieldError

__all__ = ["write_outputs", "write_files", "OUTPUT_NAMES", "FOXGLOVE_GEOJSON_SCHEMA", "CELLS_TOPIC",
           "TRACK_TOPIC"]

OUTPUT_NAMES = ("map.geojson", "map.png", "map.mcap")
CELLS_TOPIC = "/field_map"
TRACK_TOPIC = "/field_track"
#: Foxglove's schema of ``foxglove.GeoJSON`` (a single string field), as jsonschema
FOXGLOVE_GEOJSON_SCHEMA = {
    "title": "foxglove.GeoJSON",
    "description": "GeoJSON data for annotating maps",
    "type": "object",
    "properties": {"geojson": {"type": "string",
                               "description": "GeoJSON data encoded as a UTF-8 string"}},
}


def _targets(fmap, out_dir: Path, force: bool) -> List[Path]:
    if out_dir.exists() and not out_dir.is_dir():
        raise FieldError(f"--out {out_dir} is a file, not a directory", "--out")
    inputs = {Path(b.path).resolve() for b in fmap.bags}
    if out_dir.resolve() in inputs or any(p in out_dir.resolve().parents for p in inputs):
        raise FieldError(f"--out {out_dir} is (inside) an input bag: choose another "
                         "directory", "--out")
    paths = [out_dir / n for n in OUTPUT_NAMES]
    if not force:
        there = [str(p) for p in paths if p.exists()]
        if there:
            raise FieldError(f"{', '.join(there)} exist{'s' if len(there) == 1 else ''} "
                             "(use --force to replace)", "--out")
    return paths


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_files(fmap, paths) -> None:
    """Write the three files (see the module docstring) to ``paths`` {name in
    :data:`OUTPUT_NAMES`: path}, each straight to its path (no temporary name: the caller's
    rule; a name missing from ``paths`` is not written)."""
    doc = fmap.geojson()
    writers = {"map.geojson": lambda p: _geojson(doc, p), "map.png": lambda p: _png(fmap, p),
               "map.mcap": lambda p: _mcap(fmap, doc, p)}
    for name in OUTPUT_NAMES:
        if name in paths:
            writers[name](Path(paths[name]))


def write_outputs(fmap, out_dir: Path, force: bool = False) -> List[str]:
    """Write the three files into ``out_dir`` (created if needed), each to a temporary name
    moved into place; FieldError for an existing one without ``force`` or an ``out_dir``
    that is (inside) an input bag.  Their paths."""
    paths = _targets(fmap, out_dir, force)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = fmap.geojson()
    _atomic(paths[0], lambda tmp: _geojson(doc, tmp))
    _atomic(paths[1], lambda tmp: _png(fmap, tmp))
    _atomic(paths[2], lambda tmp: _mcap(fmap, doc, tmp))
    return [str(p) for p in paths]


def _geojson(doc: dict, path: Path) -> None:
    with open(path, "w") as f:
        json.dump(doc, f, indent=1, allow_nan=False)
        f.write("\n")


def _mcap(fmap, doc: dict, path: Path) -> None:
    from mcap.writer import Writer
    t = int(fmap.start_ns)
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="tire_traction")
        sid = w.register_schema(name="foxglove.GeoJSON", encoding="jsonschema",
                                data=json.dumps(FOXGLOVE_GEOJSON_SCHEMA).encode())
        for topic, body in ((CELLS_TOPIC, doc), (TRACK_TOPIC, fmap.track_geojson())):
            cid = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            w.add_message(channel_id=cid, log_time=t, publish_time=t, sequence=0,
                          data=json.dumps({"geojson": json.dumps(body, allow_nan=False)}
                                          ).encode())
        w.finish()


def _nice(length: float) -> float:
    """A round scale-bar length [m] of about ``length``."""
    if length <= 0:
        return 1.0
    p = 10 ** math.floor(math.log10(length))
    for m in (5, 2.5, 2, 1):
        if m * p <= length:
            return m * p
    return p


def _png(fmap, path: Path) -> None:
    import matplotlib
    from matplotlib import cm, colors
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from ..config import PARAMETERS
    g = fmap.grid
    name = fmap.parameters[0]
    unit = PARAMETERS[name].unit if name in PARAMETERS else ""
    cells = fmap.cells
    tracks = [g.project(lon, lat) + (work,) for lon, lat, work in fmap.track if lon.size]
    if cells:
        e0 = min(c.easting_m for c in cells)
        n0 = min(c.northing_m for c in cells)
    elif tracks:
        e0 = math.floor(float(np.min(tracks[0][0])) / g.cell_m) * g.cell_m
        n0 = math.floor(float(np.min(tracks[0][1])) / g.cell_m) * g.cell_m
    else:
        e0 = n0 = 0.0
    vals = [c.soil[name].value for c in cells if c.soil[name].determined]
    lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    norm = colors.Normalize(lo, hi)
    cmap = matplotlib.colormaps["viridis"]
    xs = [c.easting_m - e0 for c in cells] + [c.easting_m - e0 + g.cell_m for c in cells]
    ys = [c.northing_m - n0 for c in cells] + [c.northing_m - n0 + g.cell_m for c in cells]
    for t in tracks:
        xs += [float(np.min(t[0])) - e0, float(np.max(t[0])) - e0]
        ys += [float(np.min(t[1])) - n0, float(np.max(t[1])) - n0]
    pad = 0.15 * g.cell_m
    x_lo, x_hi = min(xs + [0.0]) - pad, max(xs + [g.cell_m]) + pad
    y_lo, y_hi = min(ys + [0.0]) - 0.9 * g.cell_m, max(ys + [g.cell_m]) + pad
    width = x_hi - x_lo
    height = y_hi - y_lo
    fig_w = 10.0
    fig_h = max(3.5, min(12.0, 0.8 * fig_w * height / width + 1.8))
    fig = Figure(figsize=(fig_w, fig_h))
    FigureCanvasAgg(fig)                # Agg, without pyplot (no figure manager, no GUI)
    ax = fig.subplots()
    for c in cells:
        x, y = c.easting_m - e0, c.northing_m - n0
        sv = c.soil[name]
        if sv.determined:
            ax.add_patch(Rectangle((x, y), g.cell_m, g.cell_m, facecolor=cmap(norm(sv.value)),
                                   edgecolor="white", linewidth=1.0))
            text = f"{sv.value:.3g}"
        else:
            ax.add_patch(Rectangle((x, y), g.cell_m, g.cell_m, facecolor="0.88",
                                   edgecolor="white", hatch="//", linewidth=1.0))
            text = "?"
        ax.text(x + g.cell_m / 2, y + g.cell_m * 0.62, text, ha="center", va="center",
                fontsize=9, color="black" if not sv.determined or norm(sv.value) > 0.45
                else "white", weight="bold")
        ax.text(x + g.cell_m / 2, y + g.cell_m * 0.3, f"n={c.samples}", ha="center",
                va="center", fontsize=6.5, color="0.2" if not sv.determined
                or norm(sv.value) > 0.45 else "0.9")
    first = True
    for e, n, work in tracks:
        x, y = e - e0, n - n0
        ax.plot(x, y, color="0.45", lw=0.7, ls=(0, (3, 2)), zorder=3,
                label="track (turns, no pass)" if first else None)
        xw = np.where(work, x, np.nan)
        yw = np.where(work, y, np.nan)
        ax.plot(xw, yw, color="crimson", lw=1.1, zorder=4,
                label="track in a pass (mapped)" if first else None)
        first = False
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, fraction=0.035, pad=0.02)
    cb.set_label(f"{name} [{unit}]" if unit and unit != "-" else name)
    # scale bar (lower left, below the cells) and north arrow (upper right)
    bar = _nice(width / 4)
    xb, yb = x_lo + pad, y_lo + 0.5 * g.cell_m
    ax.plot([xb, xb + bar], [yb, yb], color="black", lw=3, solid_capstyle="butt", zorder=5)
    ax.text(xb + bar / 2, yb - 0.1 * g.cell_m, f"{bar:g} m", ha="center", va="top",
            fontsize=8)
    ax.annotate("N", xy=(x_hi - 0.4 * g.cell_m, yb + 0.45 * g.cell_m),
                xytext=(x_hi - 0.4 * g.cell_m, yb - 0.15 * g.cell_m),
                arrowprops={"arrowstyle": "-|>", "color": "black"}, ha="center",
                va="top", fontsize=9, weight="bold")
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    ax.set_aspect("equal")
    ax.set_xlabel(f"east [m] from E {e0:.0f} (UTM {g.zone}, EPSG:{g.epsg})")
    ax.set_ylabel(f"north [m] from N {n0:.0f}")
    nd = fmap.determined_cells
    ax.set_title(f"{name} per {g.cell_m:g}-m cell ({fmap.model}; others as configured): "
                 f"{nd} of {len(cells)} cells determined (hatched: undetermined)",
                 fontsize=9.5)
    if tracks:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8,
                  frameon=False)
    # fixed margins [in] for the labels, the title and the legend below (no layout engine:
    # tight_layout measured every text once more, a fifth of the drawing time)
    fig.subplots_adjust(left=0.85 / fig_w, right=1 - 0.8 / fig_w, top=1 - 0.42 / fig_h,
                        bottom=(1.05 if tracks else 0.7) / fig_h)
    fig.savefig(path, dpi=110, format="png", pil_kwargs={"compress_level": 3})
