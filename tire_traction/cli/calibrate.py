"""``tire-traction calibrate BAG``: fit soil parameters to a recorded run (the library is
:mod:`tire_traction.analysis.calibration`; see docs/beyond.md).

Exit 0 also for an ill-posed fit (the warnings say so); 2 for bad input (bag, segmentation,
parameters, unknown model or parameter name, an output that exists without ``--force``, is
an input or cannot be written); 130 / 143 when stopped by SIGINT / SIGTERM (no output
written: docs/faults.md, "Outputs, options and interrupts").
"""
from __future__ import annotations

import json
import sys

from ..analysis.calibration import (CalibrationError, format_result, parameter_bounds,
                                    read_points, write_params_yaml)
from ..analysis.runscore import calibrate_document, calibrate_run
from ..bagio import BagError
from ..errors import AnalysisError, ModelError, ParameterError
from ..model import MODEL_KINDS
from .common import (ArgumentParser, Number, Outputs, add_number, add_run_arguments, command,
                     error, jsonable, load_model_params, run_topics, segmentation_config,
                     strip_ros_args, vehicle_header, vehicle_setup, warn)

__all__ = ["main"]

PROG = "tire-traction calibrate"


def _window_range() -> Number:
    from ..config import IDENTIFY_PARAMETERS
    spec = IDENTIFY_PARAMETERS["identify.window_s"]
    lo, hi = spec.min_value, spec.max_value
    return Number(float, lo, hi, unit="s")


def _parser():
    ap = ArgumentParser(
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
    add_number(ap, "--window", type=_window_range(), metavar="S", default=None,
               help="--online: identify.window_s [s] (default: the params file's, "
                    "else 1800)")
    add_run_arguments(ap)
    return ap


@command(PROG)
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
    outs = Outputs(args.force, {"BAG": args.bag, "--params": args.params})
    outs.file("--out", args.out)
    outs.file("--json", args.json)
    outs.check()
    with outs:
        return _run(args, argv, outs)


def _run(args, argv, outs) -> int:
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
    outs.reserve()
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
        with outs.writing("--out") as path:
            write_params_yaml(path, res, head)
            if setup is not None:
                from ..config.vehicle import vehicle_yaml_lines
                with open(path, "a") as fh:
                    fh.write("\n".join(vehicle_yaml_lines(setup["vehicle"])) + "\n")
    if args.json:
        doc = jsonable(calibrate_document(res, seg, info, args.params, setup, args.out))
        with outs.open("--json") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
    outs.commit()
    for opt in ("--out", "--json"):
        if opt in outs:
            print(f"wrote {outs.final(opt)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
