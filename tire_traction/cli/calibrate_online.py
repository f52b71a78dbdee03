"""``tire-traction calibrate BAG --online [--json OUT] [--plot PNG]``: the node's online soil
identification (:mod:`tire_traction.analysis.identification`) over a recorded run, and how
its estimate converges, against the offline fit of the same passes
(:func:`~tire_traction.analysis.calibration.calibrate`).

The ``identify.*`` parameters come from ``--params`` (a node params file works), ``--fit``
(``identify.parameters``) and ``--window`` (``identify.window_s``).  JSON: ``final``
(``{name: {value, ci95: [lo, hi], determined}}``), ``optimal_slip`` (``{slip, efficiency,
soil}``: the slip of best tractive efficiency for the final values when determined, else
for the configured ones), ``history`` (one ``{t_s, pass, values, ci95}`` per refit), and
``offline`` (the offline fit, same form as ``final``) and ``inside_offline_from_pass``.
Exit 0 (also when the estimate stays undetermined); 2 for bad input.
"""
from __future__ import annotations

import json
import math

from ..analysis.calibration import CalibrationError, TractorPredictor, calibrate
from ..analysis.identification import run_online
from ..bagio import BagError
from ..config import identify_parameters_from_file, identify_settings
from ..errors import AnalysisError, ModelError, ParameterError
from .common import (Outputs, error, json_document, load_model_params, run_topics,
                     segmentation_config, vehicle_header, vehicle_setup, warn)

__all__ = ["run", "inside_from"]


def inside_from(history, offline) -> int | None:
    """The first pass number from which every later estimate (and the final one) lies
    inside the offline 95 % interval of every parameter, or None."""
    first = None
    for h in history:
        inside = all(n in offline and offline[n]["determined"]
                     and offline[n]["ci95"][0] <= v <= offline[n]["ci95"][1]
                     for n, v in h.values.items())
        if inside and first is None:
            first = h.pass_number
        elif not inside:
            first = None
    return first


def _settings(args):
    raw = identify_parameters_from_file(args.params) if args.params else {}
    if args.fit is not None:
        raw["identify.parameters"] = [s.strip() for s in args.fit.split(",") if s.strip()]
    if args.window is not None:
        raw["identify.window_s"] = args.window
    return identify_settings(raw)[0]


def _g(x, fmt=".4g"):
    return "—" if x is None or not math.isfinite(x) else format(x, fmt)


def _report(ident, est, offline, first, path, n_passes) -> str:
    names = list(est.parameters)
    title = (f"{path}: {n_passes} pass(es); online identification of "
             f"{', '.join(names)} ({ident.kind} model, window {ident.settings.window_s:g} s, "
             f"slip errors {'on' if ident.settings.slip_errors else 'off'}, SE shrinkage "
             f"{ident.settings.se_shrinkage:g}, outlier threshold "
             f"{ident.settings.outlier_threshold:g})")
    lines = [title, ""]
    head = f"{'pass':>4} {'t s':>7} {'used':>4}  " + "  ".join(f"{n:<34}" for n in names)
    lines.append(head)
    for h in ident.history:
        cells = []
        for n in names:
            lo, hi = h.ci95[n]
            ci = f"[{_g(lo)}, {_g(hi)}]" if math.isfinite(lo) else "undetermined"
            cells.append(f"{h.values[n]:<10.4g} {ci:<23}")
        lines.append(f"{h.pass_number:>4} {h.t_s:>7.1f} {h.passes_used:>4}  "
                     + "  ".join(cells))
    lines.append("")
    lines.append(f"{'parameter':<26}{'unit':>6}{'online':>12}   {'95 % interval':<24}"
                 f"{'offline':>10}   {'offline 95 %':<24}")
    for n, pe in est.parameters.items():
        ci = (f"[{pe.ci95[0]:.4g}, {pe.ci95[1]:.4g}]" if pe.determined else "undetermined")
        off = offline.get(n)
        oci = (f"[{off['ci95'][0]:.4g}, {off['ci95'][1]:.4g}]"
               if off and off["determined"] else "undetermined")
        ov = f"{off['value']:.5g}" if off else "—"
        lines.append(f"{n:<26}{pe.unit:>6}{pe.value:>12.5g}   {ci:<24}{ov:>10}   {oci:<24}")
    lines.append("")
    if est.determined:
        lines.append(f"determined from {est.passes_used} pass(es)"
                     + (f"; set aside as outliers: pass(es) "
                        f"{', '.join(map(str, est.rejected))}" if est.rejected else ""))
    else:
        lines.append(f"UNDETERMINED: {est.reason} (the configured values stay in use)")
    o = est.optimum
    if o is not None and o.found:
        soil = "identified" if est.determined else "configured"
        lines.append(f"optimal slip {o.slip * 100:.2f} % (tractive efficiency "
                     f"{o.efficiency:.3f}) for the {soil} soil values")
    if first is not None:
        lines.append(f"inside the offline 95 % interval from pass {first} on")
    elif offline:
        lines.append("the online estimate is not inside the offline 95 % interval at the end")
    return "\n".join(lines)


def _plot(path, ident, est, offline) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    names = list(est.parameters)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 3.0 * len(names)), sharex=True,
                             squeeze=False)
    hist = ident.history
    t = np.array([h.t_s for h in hist])
    for ax, n in zip(axes[:, 0], names):
        v = np.array([h.values[n] for h in hist])
        lo = np.array([h.ci95[n][0] for h in hist])
        hi = np.array([h.ci95[n][1] for h in hist])
        det = np.isfinite(lo)
        if det.any():
            ax.errorbar(t[det], v[det], yerr=[v[det] - lo[det], hi[det] - v[det]], fmt="o",
                        capsize=3, label="online estimate, 95 % interval")
        if (~det).any():
            ax.plot(t[~det], v[~det], "o", mfc="none", color="grey",
                    label="undetermined (configured value in use)")
        off = offline.get(n)
        if off is not None:
            ax.axhline(off["value"], color="k", lw=1.2, label="offline fit (calibrate)")
            if off["determined"]:
                ax.axhspan(off["ci95"][0], off["ci95"][1], color="k", alpha=0.08,
                           label="offline 95 % interval")
        ax.set_ylabel(f"{n} [{est.parameters[n].unit}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("time since the first sample [s]")
    fig.suptitle("Online soil identification: estimate at the end of each pass")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args, prog: str, argv=()) -> int:
    """The ``--online`` mode of :mod:`tire_traction.cli.calibrate` (parsed ``args``; the
    command line ``argv`` tells which run options were given, for the tractor level)."""
    if args.out:
        return error(prog, "--out is not used with --online (the offline calibrate writes "
                           "the params file)")
    outs = Outputs(args.force, {"BAG": args.bag, "--params": args.params})
    outs.file("--json", args.json)
    outs.file("--plot", args.plot, plot=True)
    outs.check()
    with outs:
        return _run(args, prog, argv, outs)


def _run(args, prog, argv, outs) -> int:
    try:
        params = load_model_params(args.params)
        settings = _settings(args)
        setup = vehicle_setup(args, list(argv))   # vehicle.kind: tractor -> tractor level
    except (ParameterError, OSError) as exc:
        return error(prog, f"parameters: {exc}")
    try:
        predictor = (TractorPredictor(params, setup["vehicle"], args.model)
                     if setup is not None else None)
        cfg = segmentation_config(args)
        topics = run_topics(args)
        outs.reserve()
        ident, info = run_online(args.bag, params, settings, config=cfg, topics=topics,
                                 model=args.model, record=True, predictor=predictor)
    except (CalibrationError, ParameterError, ModelError) as exc:
        return error(prog, str(exc))
    except (BagError, AnalysisError) as exc:
        return error(prog, f"{args.bag}: {exc}", getattr(exc, "warnings", ()))
    except OSError as exc:
        return error(prog, f"{args.bag}: {exc}")
    for w in list(info.warnings) + list(ident.pass_warnings):
        warn(prog, w)
    est = ident.estimate
    offline = {}
    if ident.recorded:
        try:
            res = calibrate(ident.recorded, params, ident.kind, list(est.parameters),
                            cross_validate=False, predictor=predictor)
            offline = {n: {"value": fp.value, "ci95": [fp.ci_low, fp.ci_high],
                           "determined": bool(fp.determined and math.isfinite(fp.stderr))}
                       for n, fp in res.parameters.items()}
        except (CalibrationError, ParameterError, ModelError) as exc:
            warn(prog, f"no offline fit: {exc}")
    else:
        warn(prog, "no usable pass in the run: nothing was identified")
    first = inside_from(ident.history, offline)
    if setup is not None:
        print(vehicle_header(setup, args.params))
    print(_report(ident, est, offline, first, info.path, ident.passes_seen))
    if not est.determined and ident.history:
        warn(prog, f"undetermined: {est.reason}")
    if args.json:
        o = est.optimum
        doc = {"final": est.final_dict(),
               "optimal_slip": ({"slip": o.slip, "efficiency": o.efficiency,
                                 "soil": "identified" if est.determined else "configured"}
                                if o is not None and o.found else None),
               "history": [h.as_dict() for h in ident.history],
               "offline": offline, "inside_offline_from_pass": first,
               "model": ident.kind, "window_s": ident.settings.window_s,
               "passes": ident.passes_seen, "rejected_passes": list(est.rejected),
               "bag": info.as_dict()}
        doc = json_document("calibrate_online", doc)
        with outs.open("--json") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
    if args.plot:
        with outs.writing("--plot") as path:
            _plot(path, ident, est, offline)
    outs.commit()
    for opt in ("--json", "--plot"):
        if opt in outs:
            print(f"wrote {outs.final(opt)}")
    return 0
