"""``DIR/report.html``: the season on one self-contained page.  Every image is a PNG in a
``data:`` URI; the page has no script, no style sheet or font to fetch, no link out: it
opens from a USB stick on a machine without network.

Sections: the season table (one row per run), the soil estimates per field over the season
(each run's value with its 95 % interval in day order, the combined estimate as a band),
the maps (each field's cells, every run of the field drawn over one another), and per run
its fig. 6 (measured pull per pass with its 95 % interval and the models' curves against
slip) and its efficiency plot (fig. 7; measured points where the bag has torque).  At most
``max_run_plots`` runs get their plots (a season of hundreds of bags: the rest are in
season.json; the page says how many were left out).

The paper's units on the page (kN, %, kPa); the data in season.json are SI.
"""
from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path
from typing import List, Optional

__all__ = ["MAX_RUN_PLOTS", "render_report", "write_report"]

#: per-run plots drawn at most (the rest: season.json)
MAX_RUN_PLOTS = 200
_DPI = 80

_CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #bbb; padding: 2px 6px; text-align: right; }
th { background: #eee; } td.l, th.l { text-align: left; }
tr.failed td { background: #fdd; }
img { max-width: 100%; display: block; margin: 0.3em 0 1em; }
h2 { border-bottom: 1px solid #999; margin-top: 1.5em; }
.note { color: #666; font-size: 0.85em; }
"""


def _esc(x) -> str:
    return html.escape("" if x is None else str(x))


def _png(fig) -> str:
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _img(uri: str, alt: str) -> str:
    return f'<img src="{uri}" alt="{_esc(alt)}">'


def _fmt(x, fmt=".3g", scale=1.0) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return format(x * scale, fmt)


def _label(x: str) -> str:
    return x if x else "(none)"


def _metric(m, kind, name):
    from .summary import metric
    return metric(m, kind, name)


# ----------------------------------------------------------------------------- table
def _table(doc) -> str:
    kinds = list(doc.get("models") or [])
    names: List[str] = []
    for r in doc["runs"]:
        for n in ((r.get("calibration") or {}).get("parameters") or {}):
            if n not in names:
                names.append(n)
    head = (["bag", "field", "tractor", "day", "status", "cached", "level", "duration min",
             "passes", "mean slip %", "mean pull kN", "mean eff."]
            + [f"RMSD {k} kN" for k in kinds] + [f"{n} (95 % CI)" for n in names]
            + ["error / notes"])
    rows = ["<tr>" + "".join(f'<th class="{"l" if i < 7 or i == len(head) - 1 else ""}">'
                             f"{_esc(h)}</th>" for i, h in enumerate(head)) + "</tr>"]
    for r in doc["runs"]:
        ok = r["status"] == "ok"
        cal = (r.get("calibration") or {}).get("parameters") or {}
        cells = [Path(r["bag"]).name, _label(r.get("field", "")), _label(r.get("tractor", "")),
                 r.get("day") or "", r["status"], "yes" if r.get("cached") else "no",
                 r.get("level") or "", _fmt(r.get("duration_s"), ".1f", 1 / 60),
                 "" if not ok else f"{r['usable_passes']} / {r['passes']}",
                 _fmt(r.get("mean_slip"), ".2f", 100), _fmt(r.get("mean_net_traction_n"),
                                                             ".3f", 1e-3),
                 _fmt(r.get("mean_efficiency"), ".3f")]
        cells += [_fmt(_metric(r.get("metrics"), k, "rmsd"), ".3f", 1e-3) for k in kinds]
        for n in names:
            fp = cal.get(n)
            cells.append("—" if not fp else
                         f"{fp['value']:.4g} [{_fmt(fp['ci95'][0], '.4g')}, "
                         f"{_fmt(fp['ci95'][1], '.4g')}]")
        notes = r.get("error") or "; ".join(x for x in (r.get("calibration_skipped"),
                                                        r.get("map_skipped")) if x)
        cells.append(notes)
        rows.append(f'<tr class="{"" if ok else "failed"}">'
                    + "".join(f'<td class="{"l" if i < 7 or i == len(cells) - 1 else ""}">'
                              f"{_esc(c)}</td>" for i, c in enumerate(cells)) + "</tr>")
    return "<table>" + "\n".join(rows) + "</table>"


# ----------------------------------------------------------------------------- soil
def _soil_section(doc) -> str:
    import matplotlib.pyplot as plt
    out = []
    for fname, f in doc["fields"].items():
        soil = f.get("soil") or {}
        if not soil:
            out.append(f"<h3>field {_esc(_label(fname))}</h3><p class='note'>no calibrated "
                       "run on this field</p>")
            continue
        fig, axes = plt.subplots(1, len(soil), figsize=(5.2 * len(soil), 3.4), squeeze=False)
        for ax, (pname, ent) in zip(axes[0], soil.items()):
            est = ent["estimates"]
            x = list(range(len(est)))
            for i, e in enumerate(est):
                lo, hi = e["ci95"]
                if e["determined"] and lo is not None and hi is not None:
                    ax.errorbar([i], [e["value"]], yerr=[[e["value"] - lo], [hi - e["value"]]],
                                fmt="o", color="C0" if e["tractor"] == est[0]["tractor"]
                                else "C1", capsize=3)
                else:
                    ax.plot([i], [e["value"]], "x", color="0.5")
            comb = ent.get("combined")
            if comb:
                ax.axhspan(comb["ci95"][0], comb["ci95"][1], color="C2", alpha=0.2,
                           label=f"combined {comb['value']:.4g} "
                                 f"[{comb['ci95'][0]:.4g}, {comb['ci95'][1]:.4g}]")
                ax.axhline(comb["value"], color="C2", lw=1)
                ax.legend(fontsize=7, loc="best")
            ax.set_xticks(x)
            ax.set_xticklabels([f"{e['day'] or '?'}\n{e['tractor']}" for e in est],
                               fontsize=7)
            ax.set(title=f"{pname} [{ent['unit']}]", xlabel="run (day, tractor)")
            ax.grid(alpha=0.3)
        fig.suptitle(f"field {_label(fname)}: soil estimates with 95 % intervals", fontsize=9)
        fig.tight_layout()
        out.append(f"<h3>field {_esc(_label(fname))}</h3>"
                   + _img(_png(fig), f"soil estimates of field {_label(fname)}"))
    return "\n".join(out)


# ----------------------------------------------------------------------------- maps
def _rings(geom):
    if not geom:
        return []
    if geom.get("type") == "Polygon":
        return [geom["coordinates"][0]]
    if geom.get("type") == "MultiPolygon":
        return [p[0] for p in geom["coordinates"]]
    return []


def _cell_value(props) -> Optional[float]:
    soil = props.get("soil") or {}
    for v in soil.values():
        if isinstance(v, dict) and isinstance(v.get("value"), (int, float)) \
                and v.get("determined", True):
            return float(v["value"])
    v = props.get("measured_net_traction_n")
    return float(v) if isinstance(v, (int, float)) else None


def _maps_section(doc) -> str:
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    out = []
    for fname in doc["fields"]:
        runs = [r for r in doc["runs"] if r.get("field", "") == fname and r.get("map")]
        if not runs:
            continue
        polys, vals, what = [], [], ""
        for r in runs:
            for feat in r["map"].get("features", []):
                props = feat.get("properties") or {}
                v = _cell_value(props)
                for ring in _rings(feat.get("geometry")):
                    polys.append([(p[0], p[1]) for p in ring])
                    vals.append(math.nan if v is None else v)
                if not what:
                    soil = props.get("soil") or {}
                    what = next(iter(soil), "") or "measured_net_traction_n"
        if not polys:
            continue
        fig, ax = plt.subplots(figsize=(6, 4.5))
        pc = PolyCollection(polys, array=vals, cmap="viridis", edgecolors="0.3",
                            linewidths=0.3)
        ax.add_collection(pc)
        ax.autoscale_view()
        ax.set_aspect(1.0 / max(math.cos(math.radians(polys[0][0][1])), 1e-6))
        fig.colorbar(pc, ax=ax, label=what)
        ax.set(xlabel="longitude [°]", ylabel="latitude [°]",
               title=f"field {_label(fname)}: {len(runs)} run(s), {len(polys)} cell(s)")
        fig.tight_layout()
        out.append(f"<h3>field {_esc(_label(fname))}</h3>"
                   + _img(_png(fig), f"map of field {_label(fname)}"))
    if not out:
        reasons = sorted({r.get("map_skipped") for r in doc["runs"] if r.get("map_skipped")})
        return ("<p class='note'>no maps: " + _esc("; ".join(reasons) or "no run has one")
                + "</p>")
    return "\n".join(out)


# ----------------------------------------------------------------------------- runs
def _run_figure(r) -> str:
    import matplotlib.pyplot as plt
    rep, curves = r["replay"], r.get("curves") or {}
    tractor = r.get("level") == "tractor"
    fig, (a6, a7) = plt.subplots(1, 2, figsize=(10, 3.6))
    s = [x * 100 for x in curves.get("slip", [])]
    for k, c in curves.items():
        if k == "slip":
            continue
        a6.plot(s, [(v if v is not None else math.nan) / 1e3 for v in c["net_traction_n"]],
                label=k)
        a7.plot(s, [v if v is not None else math.nan for v in c["efficiency"]], label=k)
    pts = rep.get("points") or []
    if pts:
        a6.errorbar([p["slip"] * 100 for p in pts],
                    [p["measured_net_traction_n"] / 1e3 for p in pts],
                    yerr=[p["ci95_halfwidth_n"] / 1e3 for p in pts], fmt="ko", capsize=3,
                    label="measured (95 % CI)")
    eff = (rep.get("efficiency") or {}).get("points") or []
    if eff:
        a7.errorbar([e["slip"] * 100 for e in eff], [e["measured_efficiency"] for e in eff],
                    yerr=[e["ci95_halfwidth"] for e in eff], fmt="ko", capsize=3,
                    label="measured (95 % CI)")
    else:
        a7.text(0.5, 0.05, "no measured efficiency (no torque in the bag)",
                transform=a7.transAxes, ha="center", fontsize=8, color="0.4")
    slip_name = "rear wheel slip [%]" if tractor else "wheel slip [%]"
    a6.set(xlabel=slip_name, ylabel="drawbar pull [kN]" if tractor else "net traction [kN]",
           title="drawbar pull" if tractor else "fig. 6: net traction")
    a7.set(xlabel=slip_name, ylabel="tractive efficiency [-]" if tractor
           else "traction efficiency [-]", ylim=(0, 1),
           title="tractive efficiency" if tractor else "fig. 7: traction efficiency")
    for a in (a6, a7):
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(Path(r["bag"]).name, fontsize=9)
    fig.tight_layout()
    return _png(fig)


def _runs_section(doc, max_run_plots: int) -> str:
    out, drawn = [], 0
    ok = [r for r in doc["runs"] if r["status"] == "ok" and r.get("replay")]
    for r in ok[:max_run_plots]:
        out.append(f"<h3>{_esc(r['bag'])}</h3><p class='note'>field {_esc(_label(r['field']))}"
                   f", tractor {_esc(_label(r['tractor']))}, day {_esc(r.get('day') or '?')}; "
                   f"{r['usable_passes']} of {r['passes']} passes scored</p>"
                   + _img(_run_figure(r), f"fig. 6 and efficiency of {r['bag']}"))
        drawn += 1
    if len(ok) > drawn:
        out.append(f"<p class='note'>{len(ok) - drawn} more scored run(s) not drawn (at most "
                   f"{max_run_plots}); their numbers are in season.json</p>")
    return "\n".join(out)


# ----------------------------------------------------------------------------- page
def render_report(doc: dict, max_run_plots: int = MAX_RUN_PLOTS) -> str:
    """The page (HTML text) of a season.json document."""
    import matplotlib
    matplotlib.use("Agg")
    gen = doc.get("generated_by") or {}
    head = (f"{doc['bags']} bag(s): {doc['scored']} scored ({doc['cached']} from the cache), "
            f"{doc['failed']} failed; models {', '.join(doc.get('models') or [])}; "
            f"calibrated: {doc.get('calibrate') or 'none'}; "
            + (f"on {doc['scheduler']}" if doc.get("scheduler")
               else f"{doc.get('jobs')} local worker(s)"))
    fields = ", ".join(f"{_label(k)} ({v['runs']})" for k, v in doc["fields"].items())
    tractors = ", ".join(f"{_label(k)} ({v['runs']})" for k, v in doc["tractors"].items())
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        "<title>tire-traction season</title>", f"<style>{_CSS}</style></head><body>",
        "<h1>tire-traction season</h1>",
        f"<p>{_esc(head)}</p><p class='note'>fields: {_esc(fields)}; tractors: "
        f"{_esc(tractors)}; {_esc(gen.get('package', ''))} {_esc(gen.get('version', ''))}; "
        "numbers in season.json (SI), season.csv</p>",
        "<h2>Season</h2>", _table(doc),
        "<h2>Soil estimates per field over the season</h2>", _soil_section(doc),
        "<h2>Maps</h2>", _maps_section(doc),
        "<h2>Runs: fig. 6 and efficiency</h2>", _runs_section(doc, max_run_plots),
        "</body></html>"]
    return "\n".join(parts) + "\n"


def write_report(path, doc: dict, max_run_plots: int = MAX_RUN_PLOTS) -> None:
    """Write :func:`render_report` of ``doc`` to ``path`` atomically."""
    from .cache import write_atomic
    write_atomic(path, render_report(doc, max_run_plots))
