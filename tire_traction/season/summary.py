"""``season.json`` and ``season.csv``: every run with its status and numbers, and the
summaries per field and per tractor (schema: ``tire_traction/schemas/season.schema.json``).

Per field and per tractor: the runs (scored / failed), their total duration [s] and passes,
the mean slip and mean measured pull over the usable passes of the scored runs (each pass
counts once), the mean measured efficiency of the runs that have one; per tractor also the
mean r² and RMSD [N] of each model kind over its runs; per field the soil estimates of each
calibrated run in ``day`` order with their 95 % intervals, and their inverse-variance
weighted combination over the runs where the value is determined (value
sum(x_i / se_i^2) / sum(1 / se_i^2), standard error 1 / sqrt(sum(1 / se_i^2)), interval
+- 1.96 standard errors: independent runs on one soil).
"""
from __future__ import annotations

import csv
import io
import math
from typing import Dict, List, Optional, Sequence

__all__ = ["season_document", "write_csv", "csv_text", "metric"]

_Z95 = 1.959963984540054


def metric(metrics: Optional[dict], kind: str, name: str):
    """A Schunn-Wallach measure of ``kind`` from replay's metrics (``rmsd`` / ``mad`` in N,
    whichever spelling the replay document uses: ``rmsd_n`` or ``rmsd``)."""
    m = (metrics or {}).get(kind) or {}
    for key in (f"{name}_n", name):
        if key in m:
            return m[key]
    return None


def _weighted_mean(pairs):
    pairs = [(v, w) for v, w in pairs if v is not None and w]
    tot = sum(w for _, w in pairs)
    return sum(v * w for v, w in pairs) / tot if tot else None


def _mean(values):
    v = [x for x in values if x is not None]
    return sum(v) / len(v) if v else None


def _day_key(run):
    d = run.get("day") or ""
    return (0, float(d), run["bag"]) if _is_number(d) else (1, d, run["bag"])


def _is_number(text) -> bool:
    try:
        return math.isfinite(float(text))
    except (TypeError, ValueError):
        return False


def _group(runs: List[dict], label: str) -> Dict[str, List[dict]]:
    out: Dict[str, List[dict]] = {}
    for r in runs:
        out.setdefault(r.get(label) or "", []).append(r)
    return dict(sorted(out.items()))


def _common(runs: List[dict]) -> dict:
    ok = [r for r in runs if r["status"] == "ok"]
    return {
        "runs": len(runs), "scored": len(ok), "failed": len(runs) - len(ok),
        "bags": [r["bag"] for r in runs],
        "duration_s": sum(r["duration_s"] or 0.0 for r in ok),
        "passes": sum(r["passes"] or 0 for r in ok),
        "usable_passes": sum(r["usable_passes"] or 0 for r in ok),
        "mean_slip": _weighted_mean((r["mean_slip"], r["usable_passes"]) for r in ok),
        "mean_net_traction_n": _weighted_mean((r["mean_net_traction_n"], r["usable_passes"])
                                              for r in ok),
        "mean_efficiency": _mean(r["mean_efficiency"] for r in ok),
    }


def _soil(runs: List[dict]) -> dict:
    out: Dict[str, dict] = {}
    for r in sorted(runs, key=_day_key):
        cal = r.get("calibration")
        if r["status"] != "ok" or not cal:
            continue
        for name, fp in cal["parameters"].items():
            ent = out.setdefault(name, {"unit": fp["unit"], "estimates": []})
            ent["estimates"].append({"bag": r["bag"], "day": r.get("day") or "",
                                     "tractor": r.get("tractor") or "", "model": cal["model"],
                                     "value": fp["value"], "stderr": fp["stderr"],
                                     "ci95": fp["ci95"], "determined": fp["determined"]})
    for ent in out.values():
        use = [e for e in ent["estimates"] if e["determined"] and e["stderr"]
               and math.isfinite(e["stderr"]) and e["stderr"] > 0]
        if use:
            w = [1.0 / e["stderr"] ** 2 for e in use]
            value = sum(wi * e["value"] for wi, e in zip(w, use)) / sum(w)
            se = 1.0 / math.sqrt(sum(w))
            ent["combined"] = {"value": value, "stderr": se,
                               "ci95": [value - _Z95 * se, value + _Z95 * se],
                               "runs": len(use)}
        else:
            ent["combined"] = None
    return out


def _tractor_metrics(runs: List[dict]) -> dict:
    kinds = []
    for r in runs:
        for k in (r.get("metrics") or {}):
            if k not in kinds:
                kinds.append(k)
    return {k: {"mean_r2": _mean(metric(r.get("metrics"), k, "r2") for r in runs),
                "mean_rmsd_n": _mean(metric(r.get("metrics"), k, "rmsd") for r in runs)}
            for k in kinds}


def season_document(runs: Sequence[dict], meta: dict) -> dict:
    """The ``season.json`` document of ``runs`` (one result per bag, in the season's order,
    each with ``bag``, ``field``, ``tractor``, ``day``, ``cached``) and ``meta`` (the call:
    paths, params, models, options, jobs, scheduler)."""
    runs = list(runs)
    fields = {}
    for name, rs in _group(runs, "field").items():
        fields[name] = {**_common(rs), "tractors": sorted({r.get("tractor") or "" for r in rs}),
                        "soil": _soil(rs)}
    tractors = {}
    for name, rs in _group(runs, "tractor").items():
        levels = sorted({r["level"] for r in rs if r.get("level")})
        tractors[name] = {**_common(rs), "fields": sorted({r.get("field") or "" for r in rs}),
                          "levels": levels, "metrics": _tractor_metrics(rs)}
    from ..schemas import stamp
    ok = sum(r["status"] == "ok" for r in runs)
    return stamp("season", {**meta, "bags": len(runs), "scored": ok, "failed": len(runs) - ok,
                            "cached": sum(bool(r.get("cached")) for r in runs),
                            "runs": runs, "fields": fields, "tractors": tractors})


#: season.csv columns before the per-model and per-parameter ones
CSV_COLUMNS = ["bag", "field", "tractor", "day", "status", "cached", "level", "duration_s",
               "passes", "usable_passes", "mean_slip", "mean_net_traction_n",
               "mean_efficiency"]


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def csv_text(doc: dict) -> str:
    """``season.csv``: one row per run; per model kind ``r2_<kind>``, ``rmsd_n_<kind>``; per
    calibrated parameter its value and 95 % interval; the error of a failed run."""
    runs = doc["runs"]
    kinds, names = [], []
    for r in runs:
        for k in (r.get("metrics") or {}):
            if k not in kinds:
                kinds.append(k)
        for n in ((r.get("calibration") or {}).get("parameters") or {}):
            if n not in names:
                names.append(n)
    head = CSV_COLUMNS + [f"{m}_{k}" for k in kinds for m in ("r2", "rmsd_n")]
    head += [f"{n}{s}" for n in names for s in ("", "_ci95_low", "_ci95_high")]
    head += ["calibration_model", "error"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for r in runs:
        row = [_cell(r.get(c)) for c in CSV_COLUMNS]
        for k in kinds:
            row += [_cell(metric(r.get("metrics"), k, "r2")),
                    _cell(metric(r.get("metrics"), k, "rmsd"))]
        cal = r.get("calibration") or {}
        for n in names:
            fp = (cal.get("parameters") or {}).get(n)
            row += [_cell(fp["value"]), _cell(fp["ci95"][0]), _cell(fp["ci95"][1])] if fp \
                else ["", "", ""]
        row += [_cell(cal.get("model")), _cell(r.get("error"))]
        w.writerow(row)
    return buf.getvalue()


def write_csv(path, doc: dict) -> None:
    """Write :func:`csv_text` of ``doc`` to ``path`` atomically."""
    from .cache import write_atomic
    write_atomic(path, csv_text(doc))
