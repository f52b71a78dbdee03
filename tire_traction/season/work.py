"""The work of one bag, run in a worker (a process of the local pool, a Dask worker, or the
season's own process with ``--jobs 1``): what ``tire-traction replay`` computes (the points,
the Schunn-Wallach metrics of every model kind asked for, at the tractor level where the
params say ``vehicle.kind: tractor``), what ``tire-traction calibrate`` computes where the
run has enough passes, the field map where the bag has a position, and the run's summary
(duration, passes, mean slip, mean pull, mean efficiency, warnings).

Every number comes from :mod:`tire_traction.analysis.runscore`, the functions the two
commands call, with the same options: a bag's numbers are the single-bag commands'.

A worker keeps the models it solved (per parameter file content, model kinds and rolling
radius) between bags: a season of runs with one parameter file solves the contact patch
once per worker.  :func:`score_bag` never raises for a bag that cannot be scored: the result
says ``status: failed`` with the reason.
"""
from __future__ import annotations

import hashlib
import math
import os
import time
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Dict, Optional, Tuple

import numpy as np

from ..analysis.runscore import (apply_tractor, calibrate_document, calibrate_run, jsonable,
                                 load_node_params, load_params, replay_document,
                                 replay_run, run_models, run_topics, run_topics_for,
                                 segmentation_config, tractor_header, tractor_setup)
from ..bagio import BagError
from ..errors import TireTractionError

__all__ = ["RUN_OPTION_DEFAULTS", "CURVE_SLIP", "MIN_CALIBRATION_PASSES", "BagTask",
           "score_bag", "solved_models", "failure_result",
           "file_digest"]

#: replay's and calibrate's run options and their defaults (cli.common.add_run_arguments;
#: None: the params file's node value, else the node's default)
RUN_OPTION_DEFAULTS = {"wheel_topic": None, "ground_speed_topic": None, "force_topic": None,
                       "namespace": "", "joint": None, "rolling_radius": None, "windows": 9,
                       "trim": (5.0, 0.0), "force_threshold": 500.0, "min_speed": 0.2}
#: run option -> the node parameter it overrides in the field map's parameters
_MAP_TOPICS = {"wheel_topic": "wheel_speed_topic", "ground_speed_topic": "ground_speed_topic",
               "force_topic": "drawbar_force_topic"}
#: the slips [-] of the model curves in the report (replay's --plot grid)
CURVE_SLIP = np.linspace(0.0, 0.35, 141)
#: calibrate where the run has at least this many usable passes (and one more than the
#: fitted parameters): the leave-one-pass-out cross-validation needs it
MIN_CALIBRATION_PASSES = 3

_MODELS: Dict[tuple, dict] = {}      # this worker's solved models


@dataclass(frozen=True)
class BagTask:
    """What a worker needs to score one bag (picklable; paths as the workers see them)."""

    bag: str                                  #: the bag's path
    params: Optional[str] = None              #: params file (None: the defaults)
    params_digest: str = ""                   #: sha256 of the params file's bytes
    models: Tuple[str, ...] = ("constant", "elliptic")
    calibrate: Optional[str] = "elliptic"     #: model kind to calibrate (None: no calibration)
    options: Dict[str, Any] = field(default_factory=dict)   #: run options over the defaults
    given: Tuple[str, ...] = ()               #: '--joint' / '--rolling-radius' if given
    field_map: bool = True                    #: build the field map where there is a position
    labels: Dict[str, str] = field(default_factory=dict)


def file_digest(path) -> str:
    """sha256 (hex) of a file's bytes ('' for None)."""
    if not path:
        return ""
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def solved_models(params, kinds, setup, digest=""):
    """``{kind: model}`` of :func:`run_models`, solved once per worker for a parameter set
    (``digest`` of its file), kinds and tractor set-up."""
    key = (digest, tuple(kinds), None if setup is None else setup["rolling_radius_m"])
    models = _MODELS.get(key)
    if models is None:
        models = _MODELS[key] = run_models(params, kinds, setup)
    return models


def _finite_mean(values) -> Optional[float]:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else None


def _map_step(task, opts):
    """(geojson or None, reason it was skipped or None): ``tire-traction map BAG`` with the
    params file and the topic options of the season."""
    if not task.field_map:
        return None, "field maps off (--no-map)"
    try:
        from ..field import FieldError, build_field_map, has_position
    except ImportError:
        return None, "no field map: the field-map module is not in this version"
    params = load_node_params(task.params, {n: getattr(opts, o) for o, n in _MAP_TOPICS.items()
                                            if getattr(opts, o) is not None})
    try:
        if not has_position(task.bag, params, opts.namespace):
            return None, "no field map: the bag has no position topic"
        fm = build_field_map([task.bag], params, progress=False, namespace=opts.namespace)
        return jsonable(fm.geojson()), None
    except FieldError as exc:
        return None, f"no field map: {exc}"


def _score(task: BagTask) -> dict:
    params = load_params(task.params)
    setup = tractor_setup(task.params)
    # (params: topics, joints and radius left None come from the file, as the node reads it)
    opts = SimpleNamespace(**{**RUN_OPTION_DEFAULTS, **task.options}, params=task.params)
    apply_tractor(opts, setup, task.given)
    cfg = segmentation_config(opts)
    topics = run_topics_for(run_topics(opts), setup)
    models = solved_models(params, task.models, setup, task.params_digest)
    run = replay_run(task.bag, topics, cfg, models, setup, progress=False)
    header = tractor_header(setup, task.params) if setup is not None else None
    doc = jsonable(replay_document(run, cfg, topics, models, task.params, setup, header))
    pts = run.seg.points
    warnings = list(run.warnings)

    calibration, cal_skipped = None, None
    if task.calibrate is None:
        cal_skipped = "calibration off (--calibrate none)"
    else:
        from ..analysis.calibration import DEFAULT_FIT, segmentation_points
        nfit = len(DEFAULT_FIT.get(task.calibrate, ()))
        need = max(MIN_CALIBRATION_PASSES, nfit + 1)
        if len(pts) < need:
            cal_skipped = f"{len(pts)} usable pass(es): calibration needs {need}"
        else:
            try:
                res = calibrate_run(segmentation_points(run.seg), params, task.calibrate,
                                    setup=setup)
                calibration = jsonable(calibrate_document(res, run.seg, run.info, task.params,
                                                          setup))
                warnings += [f"calibration: {w}" for w in res.warnings]
            except TireTractionError as exc:
                cal_skipped = f"calibration failed: {exc}"

    geojson, map_skipped = _map_step(task, opts)
    result = run.result
    curves = {k: {"net_traction_n": np.asarray(m.net_traction(CURVE_SLIP), float),
                  "efficiency": np.asarray(m.efficiency(CURVE_SLIP), float)}
              for k, m in models.items()}
    return {
        "status": "ok", "error": None,
        "level": doc["level"],
        "duration_s": run.info.duration_s,
        "passes": len(run.seg.passes), "usable_passes": len(pts),
        "mean_slip": _finite_mean(p.slip for p in pts),
        "mean_net_traction_n": _finite_mean(p.measured_net_traction_n for p in pts),
        "mean_efficiency": _finite_mean(e.measured_efficiency
                                        for e in (result.efficiency_points or [])),
        "metrics": doc["metrics"],
        "efficiency_metrics": (doc.get("efficiency") or {}).get("metrics"),
        "calibration": calibration, "calibration_skipped": cal_skipped,
        "map": geojson, "map_skipped": map_skipped,
        "warnings": warnings,
        "replay": doc,
        "curves": jsonable({"slip": CURVE_SLIP, **curves}),
    }


def failure_result(task, msg) -> dict:
    """The result of a bag that could not be scored (``error``: why)."""
    return {"status": "failed", "error": msg, "level": None, "duration_s": None,
            "passes": None, "usable_passes": None, "mean_slip": None,
            "mean_net_traction_n": None, "mean_efficiency": None, "metrics": None,
            "efficiency_metrics": None, "calibration": None, "calibration_skipped": None,
            "map": None, "map_skipped": None, "warnings": [], "replay": None, "curves": None}


def score_bag(task: BagTask) -> dict:
    """Score one bag; the result (JSON-ready) has ``status`` ``ok`` or ``failed`` (with
    ``error``: the reason, as ``tire-traction replay`` words it), the run's numbers,
    ``elapsed_s`` (wall time [s]), ``cpu_s`` (CPU time of the worker's process [s]) and
    ``worker`` (host:pid)."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        out = _score(task)
    except BagError as exc:
        out = failure_result(task, str(exc))
        out["warnings"] = list(getattr(exc, "warnings", ()) or ())
    except (OSError, TireTractionError) as exc:
        out = failure_result(task, f"{task.bag}: {exc}")
        out["warnings"] = list(getattr(exc, "warnings", ()) or ())
    except Exception as exc:      # a bug on one bag must not stop the season
        out = failure_result(task, f"{task.bag}: internal error: {type(exc).__name__}: {exc}")
        out["transient"] = True
    out["elapsed_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0
    out["worker"] = f"{os.uname().nodename}:{os.getpid()}"
    return out
