"""``tire-traction calibrate BAG``: fit soil parameters to a recorded run (the library is
:mod:`tire_traction.analysis.calibration`; see docs/beyond.md).

Exit 0 also for an ill-posed fit (the warnings say so); 2 for bad input (bag, segmentation,
parameters, unknown model or parameter name, ``--out`` exists without ``--force``).
"""
from __future__ import annotations

import argparse
import json
import sys

from ..analysis.calibration import (CalibrationError, format_result, parameter_bounds,
                                    read_points, write_params_yaml)
from ..analysis.runscore import calibrate_run
from ..bagio import BagError
from ..errors import AnalysisError, ModelError, ParameterError
from ..model import MODEL_KINDS
from .common import (add_run_arguments, check_outputs, error, json_document, load_model_params,
                     run_topics, segmentation_config, strip_ros_args, vehicle_header,
                     vehicle_setup, warn)

__all__ = ["main"]

PROG = "tire-traction calibrate"


def _parser():
    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Fit model parameters (soil values) to a recorded run by weighted least "
                    "squares; print the fitted values with 95 %% confidence intervals, the "
                    "goodness of fit before / after and leave-one-pass-out; write a ROS 2 "
                    "params YAML the estimator node takes as is. Exit 0 also for an "
                    "ill-posed fit (warnings say so); 2 for bad input. See docs/beyond.md.")
    ap.add_argument("bag", help="rosbag2 directory or .mcap file (as for tire-traction replay)")
    ap.add_argument("--model", default="elliptic", choices=list(MODEL_KINDS),
                    help="model to calibrate (default elliptic)")
    ap.add_argument("--fit", metavar="LIST", default=None,
                    help="comma-separated parameters to fit (default: "
                         "soil.cohesion_kpa,soil.shear_modulus_m for constant/elliptic, "
                         "soil.cone_index_kpa for brixius/wismer_luth)")
    ap.add_argument("--params", metavar="FILE",
                    help="starting parameters (ROS 2 params YAML; with vehicle.kind: tractor "
                         "the tractor's drawbar pull is fitted, docs/tractor.md)")
    ap.add_argument("--out", metavar="FILE", help="write the fitted parameters as ROS 2 "
                                                  "params YAML")
    ap.add_argument("--force", action="store_true", help="overwrite an existing --out")
    ap.add_argument("--no-cv", action="store_true",
                    help="skip the leave-one-pass-out cross-validation")
    ap.add_argument("--online", action="store_true",
                    help="run the node's online identification over the bag in stamp order "
                         "and report how its estimate converges (docs/identification.md)")
    ap.add_argument("--json", metavar="OUT", help="write the result as JSON (docs/json.md): "
                                                  "the fitted parameters, the goodness of fit "
                                                  "and the points; --online: the final "
                                                  "estimate, the optimal slip and the history")
    ap.add_argument("--plot", metavar="PNG", help="--online: draw each estimate with its "
                                                  "interval against time, the offline fit "
                                                  "as a line")
    ap.add_argument("--window", type=float, metavar="S", default=None,
                    help="--online: identify.window_s [s] (default: the params file's, "
                         "else 1800)")
    add_run_arguments(ap)
    return ap


def main(argv=None) -> int:
    argv = strip_ros_args(list(sys.argv[1:] if argv is None else argv))
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.online:
        from .calibrate_online import run
        return run(args, PROG, argv)
    if args.plot or args.window is not None:
        return error(PROG, "--plot and --window go with --online")
    bad = check_outputs({"out": args.out, "json": args.json}, args.force)
    if bad:
        return error(PROG, bad)
    names = None
    if args.fit is not None:
        names = [s.strip() for s in args.fit.split(",") if s.strip()]
        for nm in names:
            try:
                parameter_bounds(nm)
            except CalibrationError as exc:
                return error(PROG, f"--fit: {exc}")
    try:
        params = load_model_params(args.params)
        setup = vehicle_setup(args, argv)     # vehicle.kind: tractor -> the tractor level
    except (ParameterError, OSError) as exc:
        return error(PROG, f"parameters: {exc}")

    try:
        cfg = segmentation_config(args)
        t = run_topics(args)
        pts, seg, info = read_points(args.bag, cfg, t.wheel, t.ground, t.force, t.joints)
    except (BagError, AnalysisError) as exc:
        return error(PROG, f"{args.bag}: {exc}", getattr(exc, "warnings", ()))
    except OSError as exc:
        return error(PROG, f"{args.bag}: {exc}")
    for w in list(info.warnings) + list(seg.warnings):
        warn(PROG, w)

    try:
        res = calibrate_run(pts, params, args.model, names, cross_validate=not args.no_cv,
                            setup=setup)
    except (CalibrationError, ParameterError, ModelError) as exc:
        return error(PROG, str(exc))
    if setup is not None:
        print(vehicle_header(setup, args.params))
    print(f"{info.path}: {len(seg.passes)} pass(es), {len(pts)} usable")
    print(format_result(res))
    for w in res.warnings:
        warn(PROG, w)
    if args.out:
        head = [f"tire-traction calibrate {info.path} --model {res.model} --fit "
                f"{','.join(res.fit_names)}" + (f" --params {args.params}" if args.params else ""),
                f"{len(pts)} passes; chi2 = {res.chi2:.4g}, dof = {res.dof}; net traction "
                f"RMSD {res.after['rmsd_n'] / 1e3:.3f} kN fitted"
                + (f", {res.cross_validated['rmsd_n'] / 1e3:.3f} kN leave-one-out"
                   if res.cross_validated else ""),
                "ILL-POSED FIT -- do not trust the fitted values blindly:" if res.ill_posed
                else "well-posed fit"]
        head += [f"  {w}" for w in res.warnings]
        if setup is not None:
            head.insert(1, "tractor level: the drawbar pull of the tractor (vehicle.* and "
                           "axle.* below, unchanged) against the drawbar force")
        write_params_yaml(args.out, res, head)
        if setup is not None:
            from ..config.vehicle import vehicle_yaml_lines
            with open(args.out, "a") as fh:
                fh.write("\n".join(vehicle_yaml_lines(setup["vehicle"])) + "\n")
        print(f"wrote {args.out}")
    if args.json:
        doc = _document(res, seg, info, args, setup)
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
        print(f"wrote {args.json}")
    return 0


def _document(res, seg, info, args, setup) -> dict:
    """The ``calibrate --json`` document (schema ``calibrate``, docs/json.md)."""
    def loo(i):
        return None if res.predicted_cv is None else res.predicted_cv[i]
    return json_document("calibrate", {
        "model": res.model, "fit": list(res.fit_names),
        "parameters": {n: {"unit": fp.unit, "initial": fp.initial, "value": fp.value,
                           "stderr": fp.stderr, "ci95": [fp.ci_low, fp.ci_high],
                           "bounds": [fp.lower_bound, fp.upper_bound],
                           "at_bound": fp.at_bound, "determined": fp.determined}
                       for n, fp in res.parameters.items()},
        "correlation": (None if res.correlation is None else
                        {a: {b: res.correlation[i, j] for j, b in enumerate(res.fit_names)}
                         for i, a in enumerate(res.fit_names)}),
        "goodness_of_fit": {"before": res.before, "fitted": res.after,
                            "leave_one_out": res.cross_validated},
        "chi2": res.chi2, "dof": res.dof, "s2": res.s2, "t_quantile": res.t_quantile,
        "ill_posed": res.ill_posed, "success": res.success, "message": res.message,
        "evaluations": res.nfev,
        "points": [{"pass": p.index + 1, "slip": res.slip[i],
                    "measured_net_traction_n": res.data[i], "standard_error_n": res.se[i],
                    "n": int(res.n[i]), "predicted_before_n": res.predicted_before[i],
                    "predicted_fitted_n": res.predicted_after[i],
                    "predicted_leave_one_out_n": loo(i)}
                   for i, p in enumerate(seg.points)],
        "level": "tractor" if setup is not None else "single_wheel",
        "params": args.params, "out": args.out, "warnings": list(res.warnings),
        "bag": info.as_dict()})


if __name__ == "__main__":
    sys.exit(main())
