"""The field map: per-cell draft, slip, prediction and soil from runs with GNSS position
(docs/field.md).

:func:`build_field_map` runs the estimation core over each bag exactly as ``tire-traction
estimate`` does (:func:`tire_traction.estimator.offline.collect_bag`): every estimate
(``~/slip`` stamp t) carries its measured pull (``~/measured_net_traction``), the configured
model's prediction, the measured efficiency where the wheel JointState has effort, and its
position (``~/position``, the pairing rule at t).  The replay's segmentation, fed the same
samples, decides what is a pass: only estimates inside a usable pass's trimmed span are
mapped (headland turns carry no draft and make no pass).  Each estimate falls into one
square cell of the UTM grid (:mod:`.grid`).

Per cell: ``samples`` (mapped estimates), the means of slip, measured and predicted net
traction, their difference ``residual_n``, the mean measured tractive efficiency, and the
soil parameters of ``map.parameters`` identified from the cell's own data with every other
value held at its configured one, by the package's identifier
(:meth:`tire_traction.analysis.identification.OnlineIdentifier.fit_points`: its gates,
weights, outlier screen, intervals and identifiability checks).  Its points are the cell's
*crossings*: each run of consecutive estimates of one pass through the cell (a new crossing
after a gap of more than the segmentation's ``max_gap_s``), with at least two estimates per
window, is one point -- mean slip and mean pull over the replay's n_i = 9 windows, their
standard errors from the nine window means, as a pass is a point for the identifier.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..analysis.segmentation import SegmentationConfig, point_statistics, window_slices
from ..config import NODE_PARAMETERS, PARAMETERS, defaults, validate
from ..errors import FieldError
from .grid import Grid

__all__ = ["FieldMap", "Cell", "SoilValue", "BagSummary", "build_field_map", "has_position",
           "map_parameters", "DEFAULT_MAP_PARAMETERS"]

DEFAULT_MAP_PARAMETERS = ("soil.cohesion_kpa",)
_WEEK_S = 604800.0


def map_parameters(params: Mapping[str, Any]) -> Tuple[str, ...]:
    """``map.parameters`` of ``params`` (validated names; empty: the default)."""
    from ..config.identify import parse_parameter_list
    names = parse_parameter_list(params.get("map.parameters", DEFAULT_MAP_PARAMETERS),
                                 "map.parameters")
    return names or DEFAULT_MAP_PARAMETERS


def _position_topic(params: Mapping[str, Any], namespace: str = "") -> str:
    from ..analysis.runs import resolve_topic
    t = str(params.get("position_topic", NODE_PARAMETERS["position_topic"].default) or "")
    return resolve_topic(t, namespace) if t else ""


def has_position(bag, params: Mapping[str, Any], namespace: str = "") -> bool:
    """Whether ``bag`` has the ``position_topic`` of ``params`` as a NavSatFix (reads the
    bag's topic list only).  BagError for an unreadable bag."""
    from ..bagio import open_bag
    from ..signals import POSITION_TYPES, type_matches
    topic = _position_topic(params, namespace)
    if not topic:
        return False
    with open_bag(bag) as b:
        info = b.topics.get(topic)
        return info is not None and type_matches(info.msgtype, POSITION_TYPES)


@dataclass(frozen=True)
class SoilValue:
    """One identified parameter of a cell [the unit of its name]."""

    value: float
    ci95: Tuple[float, float]         #: (NaN, NaN) when undetermined
    determined: bool

    def as_dict(self) -> dict:
        return {"value": _num(self.value), "ci95": [_num(self.ci95[0]), _num(self.ci95[1])],
                "determined": bool(self.determined)}


@dataclass
class Cell:
    """One map cell: [column c, (column + 1) c) x [row c, (row + 1) c) in UTM metres."""

    column: int
    row: int
    cell_m: float
    samples: int                       #: mapped estimates
    crossings: int                     #: points given to the identifier
    slip_mean: float                   #: [-]
    measured_net_traction_n: float     #: mean [N]
    predicted_net_traction_n: float    #: mean, the configured model [N]
    residual_n: float                  #: measured - predicted [N]
    tractive_efficiency: float         #: mean measured [-]; NaN without torque
    soil: Dict[str, SoilValue]
    determined: bool                   #: every map parameter determined
    reason: str                        #: why not ('' when determined)
    polygon: list                      #: exterior ring, [[lon, lat], ...] WGS84

    @property
    def easting_m(self) -> float:
        """South-west corner [m]."""
        return self.column * self.cell_m

    @property
    def northing_m(self) -> float:
        return self.row * self.cell_m

    def properties(self) -> dict:
        """The GeoJSON properties (SI units in the names; soil values in their names')."""
        return {"cell": f"{self.column},{self.row}", "easting_m": self.easting_m,
                "northing_m": self.northing_m, "cell_m": self.cell_m,
                "samples": self.samples, "crossings": self.crossings,
                "slip_mean": _num(self.slip_mean),
                "measured_net_traction_n": _num(self.measured_net_traction_n),
                "predicted_net_traction_n": _num(self.predicted_net_traction_n),
                "residual_n": _num(self.residual_n),
                "tractive_efficiency": _num(self.tractive_efficiency),
                "soil": {k: v.as_dict() for k, v in self.soil.items()},
                "determined": bool(self.determined), "reason": self.reason}


@dataclass
class BagSummary:
    """What one bag gave the map."""

    path: str
    topics: Dict[str, str]
    estimates: int                     #: ~/slip outputs
    positioned: int                    #: ... with a position
    mapped: int                        #: ... in a pass (with pull and prediction)
    passes: int                        #: usable passes
    fixes: int                         #: NavSatFix messages
    no_fix: int                        #: ... with status < 0 (ignored)
    warnings: List[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"path": self.path, "topics": dict(self.topics), "estimates": self.estimates,
                "positioned": self.positioned, "mapped": self.mapped, "passes": self.passes,
                "fixes": self.fixes, "no_fix": self.no_fix, "warnings": list(self.warnings)}


@dataclass
class FieldMap:
    """A field map (:func:`build_field_map`)."""

    cells: List[Cell]
    grid: Grid
    parameters: Tuple[str, ...]
    bags: List[BagSummary]
    #: the track: per bag, (lon, lat, in a pass) arrays of every positioned estimate
    track: List[Tuple[np.ndarray, np.ndarray, np.ndarray]]
    warnings: List[str] = field(default_factory=list)
    model: str = ""               #: the model kind the soil is identified with
    start_ns: int = 0             #: first mapped stamp (the log time of map.mcap) [ns]

    @property
    def determined_cells(self) -> int:
        return sum(1 for c in self.cells if c.determined)

    def geojson(self) -> dict:
        """The map as an RFC 7946 FeatureCollection: one Polygon per cell (WGS84 lon/lat),
        its :meth:`Cell.properties`; foreign members ``schema_version`` and
        ``tire_traction`` (grid, parameters, bags)."""
        return {"type": "FeatureCollection", "schema_version": schema_version(),
                "tire_traction": {"projection": f"UTM zone {self.grid.zone} "
                                                f"(EPSG:{self.grid.epsg})",
                                  "epsg": self.grid.epsg, "cell_m": self.grid.cell_m,
                                  "parameters": list(self.parameters), "model": self.model,
                                  "cells": len(self.cells),
                                  "determined_cells": self.determined_cells,
                                  "bags": [b.as_dict() for b in self.bags],
                                  "warnings": list(self.warnings)},
                "features": [{"type": "Feature", "id": c.properties()["cell"],
                              "geometry": {"type": "Polygon", "coordinates": [c.polygon]},
                              "properties": c.properties()} for c in self.cells]}

    def track_geojson(self) -> dict:
        """The track as a FeatureCollection of LineStrings (``working``: in a pass)."""
        feats = []
        for k, (lon, lat, work) in enumerate(self.track):
            if lon.size < 2:
                continue
            cut = np.flatnonzero(np.diff(work.astype(np.int8))) + 1
            for seg in np.split(np.arange(lon.size), cut):
                if seg.size < 2:
                    continue
                feats.append({"type": "Feature", "geometry": {
                    "type": "LineString", "coordinates": [
                        [round(float(lon[i]), 9), round(float(lat[i]), 9)] for i in seg]},
                    "properties": {"bag": self.bags[k].path,
                                   "working": bool(work[seg[0]])}})
        return {"type": "FeatureCollection", "features": feats}

    def write(self, out_dir, force: bool = False) -> List[str]:
        """Write ``map.geojson``, ``map.png`` and ``map.mcap`` into ``out_dir`` (created if
        needed).  Existing outputs are refused without ``force`` (FieldError); each file is
        written to a temporary name and moved into place."""
        from .render import write_outputs
        return write_outputs(self, Path(out_dir), force)


def schema_version() -> int:
    """The ``schema_version`` of map.geojson (``tire_traction/schemas/map.schema.json``)."""
    from ..schemas import version
    return version("map")


def _num(x) -> Optional[float]:
    x = float(x)
    return x if math.isfinite(x) else None


def _model_params(params: Mapping[str, Any]) -> Dict[str, Any]:
    p = defaults()
    p.update({k: v for k, v in params.items() if k in PARAMETERS})
    return validate(p)


def _identifier(params: Mapping[str, Any], names, tractor: bool):
    from ..analysis.identification import OnlineIdentifier, fit_kind
    from ..config import IDENTIFY_PARAMETERS
    prior = _model_params(params)
    settings = {k: v for k, v in params.items() if k in IDENTIFY_PARAMETERS}
    settings.update({"identify.parameters": list(names), "identify.window_s": _WEEK_S})
    predictor = None
    if tractor:
        from ..analysis.calibration import TractorPredictor
        from ..config import VEHICLE_PARAMETERS, validate_vehicle
        vp = validate_vehicle({k: v for k, v in params.items() if k in VEHICLE_PARAMETERS})
        predictor = TractorPredictor(prior, vp, fit_kind(prior))
    return OnlineIdentifier(prior, settings, predictor=predictor)


def _samples(col, config: SegmentationConfig):
    """The mapped estimates of one collected bag: arrays t, slip, measured, predicted,
    efficiency, lon, lat, pass index; and the track (lon, lat, in a pass)."""
    pos = col.position
    ts = np.array(sorted(pos), dtype=np.int64)
    lon = np.array([pos[t][2] for t in ts], dtype=float)
    lat = np.array([pos[t][1] for t in ts], dtype=float)
    pidx = np.full(ts.size, -1, dtype=np.int64)
    seg = col.segmentation
    if seg is not None:
        for p in seg.passes:
            if p.skipped:
                continue
            a = np.searchsorted(ts, p.trim_start_ns, side="left")
            b = np.searchsorted(ts, p.trim_end_ns, side="right")
            pidx[a:b] = p.index
    nan = math.nan
    meas = np.array([col.measured.get(int(t), nan) for t in ts])
    pred = np.array([col.predicted.get(int(t), nan) for t in ts])
    slip = np.array([col.slip[int(t)][0] if int(t) in col.slip else nan for t in ts])
    eff = np.array([col.efficiency.get(int(t), nan) for t in ts])
    ok = (pidx >= 0) & np.isfinite(meas) & np.isfinite(pred) & np.isfinite(slip)
    track = (lon, lat, ok)
    return {"t": ts[ok], "slip": slip[ok], "measured": meas[ok], "predicted": pred[ok],
            "efficiency": eff[ok], "lon": lon[ok], "lat": lat[ok], "pass": pidx[ok]}, track


def _crossings(t, pas, bag, gap_ns: int):
    """Labels: a new crossing where the bag or the pass changes or the stamps jump by
    more than ``gap_ns`` (the cell's samples in time order)."""
    new = np.ones(t.size, dtype=bool)
    if t.size > 1:
        new[1:] = (np.diff(t) > gap_ns) | (np.diff(pas) != 0) | (np.diff(bag) != 0)
    return np.cumsum(new) - 1


def build_field_map(bags: Sequence, params: Mapping[str, Any], cell_m: float = 25.0,
                    progress: bool = False, namespace: str = "") -> FieldMap:
    """The map of ``bags`` (paths of rosbag2 directories or MCAP files of the same field)
    with the node / model parameters ``params`` (as ``tire-traction estimate`` loads them:
    topics, ``position_topic``, ``map.parameters``, the model), in square cells of
    ``cell_m`` metres.

    Raises FieldError (a bag without the position topic: the message names the bag and the
    topics it has; a position that never has a fix; ``cell_m`` not > 0), BagError (a
    missing input topic, a wrong type, an unreadable bag), ParameterError /
    ConfigurationError (bad parameters)."""
    from ..bagio import open_bag
    from ..config import is_tractor
    from ..estimator.offline import collect_bag

    if not (isinstance(cell_m, (int, float)) and math.isfinite(cell_m) and cell_m > 0):
        raise FieldError(f"--cell-m {cell_m!r}: the cell size must be a number > 0 [m]",
                         "--cell-m")
    bags = [str(b) for b in bags]
    if not bags:
        raise FieldError("no bag to map")
    names = map_parameters(params)
    _model_params(params)              # bad parameters fail before a long read
    topic = _position_topic(params, namespace)
    for b in bags:
        if not has_position(b, params, namespace):
            with open_bag(b) as bag:
                listing = ", ".join(f"{t} ({i.msgtype})" for t, i in sorted(bag.topics.items()))
                found = bag.topics.get(topic)
            if found is not None:
                raise FieldError(f"{b}: position topic {topic} has type {found.msgtype}, "
                                 f"expected sensor_msgs/msg/NavSatFix", "position_topic")
            raise FieldError(f"{b}: no position topic {topic or '(position_topic empty)'} "
                             f"(sensor_msgs/msg/NavSatFix); the bag has {listing or 'none'}",
                             "position_topic")
    cfg = SegmentationConfig()
    collected = []
    summaries: List[BagSummary] = []
    tracks = []
    per_bag = []
    for b in bags:
        col = collect_bag(b, params, namespace=namespace, progress=progress)
        pw = col.core.positioning
        if not col.position:
            why = (f"{pw.no_fix} of its {pw.received} fixes have status < 0 (no fix)"
                   if pw is not None and pw.received else "no estimate was paired with a fix")
            raise FieldError(f"{b}: the position {col.topics.get('position', topic)} never "
                             f"has a fix: {why}", "position_topic")
        smp, track = _samples(col, cfg)
        collected.append(col)
        per_bag.append(smp)
        tracks.append(track)
        npass = sum(1 for p in col.segmentation.passes if not p.skipped) \
            if col.segmentation is not None else 0
        warn = list(col.warnings)
        if col.segmentation is None:
            warn.append(f"no pass: {col.segmentation_error}")
        summaries.append(BagSummary(b, dict(col.topics), len(col.slip), len(col.position),
                                    int(smp["t"].size), npass, pw.received, pw.no_fix, warn))
    lon0, lat0 = next(((float(s["lon"][0]), float(s["lat"][0])) for s in per_bag
                       if s["t"].size), (tracks[0][0][0], tracks[0][1][0]))
    grid = Grid.for_point(lon0, lat0, cell_m)
    cells = _cells(per_bag, grid, names, params, cfg, is_tractor(params))
    from ..analysis.identification import fit_kind
    warnings = [f"{s.path}: {w}" for s in summaries for w in s.warnings]
    if not any(s["t"].size for s in per_bag):
        warnings.append("no estimate with a position lies in a pass: nothing to map")
    starts = [int(s["t"][0]) for s in per_bag if s["t"].size]
    return FieldMap(cells, grid, names, summaries,
                    [(lo, la, ok) for lo, la, ok in tracks], warnings,
                    fit_kind(_model_params(params)), min(starts) if starts else 0)


def _cells(per_bag, grid: Grid, names, params, cfg: SegmentationConfig, tractor: bool
           ) -> List[Cell]:
    keys = ("t", "slip", "measured", "predicted", "efficiency", "pass")
    if not per_bag or not any(s["t"].size for s in per_bag):
        return []
    cat = {k: np.concatenate([s[k] for s in per_bag]) for k in keys}
    bag = np.concatenate([np.full(s["t"].size, i) for i, s in enumerate(per_bag)])
    e, n = grid.project(np.concatenate([s["lon"] for s in per_bag]),
                        np.concatenate([s["lat"] for s in per_bag]))
    col, row = grid.cell_of(e, n)
    order = np.lexsort((cat["t"], bag, col, row))
    col, row, bag = col[order], row[order], bag[order]
    cat = {k: v[order] for k, v in cat.items()}
    ident = _identifier(params, names, tractor)
    windows = cfg.windows
    gap = int(round(cfg.max_gap_s * 1e9))
    bounds = np.flatnonzero((np.diff(col) != 0) | (np.diff(row) != 0)) + 1
    out: List[Cell] = []
    for idx in np.split(np.arange(col.size), bounds):
        if not idx.size:
            continue
        c, r = int(col[idx[0]]), int(row[idx[0]])
        lab = _crossings(cat["t"][idx], cat["pass"][idx], bag[idx], gap)
        pts = []
        for k in range(int(lab[-1]) + 1):
            sel = idx[lab == k]
            if sel.size < 2 * windows:
                continue
            sl = window_slices(sel.size, windows)
            fm = [float(np.mean(cat["measured"][sel][s])) for s in sl]
            sm = [float(np.mean(cat["slip"][sel][s])) for s in sl]
            f, fse, _ = point_statistics(fm)
            s, sse, _ = point_statistics(sm)
            if math.isfinite(fse) and fse > 0:
                pts.append((s, f, fse, sse))
        eff = cat["efficiency"][idx]
        eff = eff[np.isfinite(eff)]
        meas = float(np.mean(cat["measured"][idx]))
        pred = float(np.mean(cat["predicted"][idx]))
        if pts:
            a = np.array(pts)
            est = ident.fit_points(a[:, 0], a[:, 1], a[:, 2], a[:, 3])
            soil = {nm: SoilValue(float(pe.value), tuple(map(float, pe.ci95)),
                                  bool(pe.determined)) for nm, pe in est.parameters.items()}
            determined = bool(est.determined)
            reason = "" if determined else _cell_words(est.reason)
        else:
            prior = _model_params(params)
            soil = {nm: SoilValue(float(prior[nm]), (math.nan, math.nan), False)
                    for nm in names}
            determined = False
            reason = (f"no crossing of the cell with at least {2 * windows} estimates "
                      f"({windows} windows of 2): too short a stretch of pass in the cell")
        out.append(Cell(c, r, grid.cell_m, int(idx.size), len(pts),
                        float(np.mean(cat["slip"][idx])), meas, pred, meas - pred,
                        float(np.mean(eff)) if eff.size else math.nan, soil, determined,
                        reason, grid.corners_lonlat(c, r)))
    return out


def _cell_words(reason: str) -> str:
    """The identifier's reason in the cell's terms (its points are the cell's crossings)."""
    return (reason.replace("pass(es) in the window", "crossing(s) of the cell")
            .replace("pass(es)", "crossing(s)").replace("passes", "crossings"))
