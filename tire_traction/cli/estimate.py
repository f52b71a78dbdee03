"""``tire-traction estimate BAG [--params FILE] [--out DIR] [--force]`` /
``ros2 run tire_traction estimate BAG``: run the estimator over a recorded run and write what
the live node would have logged (:mod:`tire_traction.estimator.offline`).

The params file is the node's (``config/u650_sandy_loam.yaml``, or a calibrated one): model
parameters and node parameters alike.  Exit 0 when the log was written; 2 for bad input
(missing topic, wrong type, unreadable bag, an input topic none of whose messages is
usable, bad parameters, an output that exists without ``--force``, is an input or cannot be
written); 130 / 143 when stopped by SIGINT / SIGTERM.  The log (and ``--json``) is written
under a temporary name beside it and moved into place at the end: a failed or stopped call
leaves what was there (docs/faults.md, "Outputs, options and interrupts").
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .common import (ArgumentParser, Outputs, command, error, json_document, load_node_params,
                     strip_ros_args, warn)

__all__ = ["main"]

PROG = "tire-traction estimate"


def _parser():
    ap = ArgumentParser(
        prog=PROG,
        description="Run the estimator core over a recorded run (in header-stamp order) and "
                    "write a rosbag2 MCAP directory with the inputs, every output the live "
                    "node would have published (same topics, types, stamps, values) and "
                    "/diagnostics. See docs/node.md.")
    ap.add_argument("bag", help="rosbag2 directory (mcap or sqlite3) or a .mcap file")
    ap.add_argument("--params", metavar="FILE",
                    help="ROS 2 params YAML of the node (model and node parameters)")
    ap.add_argument("--out", metavar="DIR",
                    help="output rosbag2 directory (default ./<bag name>_estimate)")
    ap.add_argument("--namespace", default="", metavar="NS",
                    help="namespace the node would run in: resolves its relative input "
                         "topics and names its outputs (default: none)")
    ap.add_argument("--json", metavar="FILE",
                    help="also write a summary as JSON (docs/json.md): messages in and out "
                         "per topic, the model, the soil identification, the warnings")
    ap.add_argument("--force", action="store_true", help="replace an existing --out / --json")
    ap.add_argument("--quiet", action="store_true", help="no summary")
    return ap


@command(PROG)
def main(argv=None) -> int:
    argv = strip_ros_args(list(sys.argv[1:] if argv is None else argv))
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    out = Path(args.out or f"{Path(args.bag).resolve().name}_estimate")
    outs = Outputs(args.force, {"BAG": args.bag, "--params": args.params})
    outs.directory("--out", out)
    outs.file("--json", args.json)
    outs.check()                   # nothing touched before every input is checked
    with outs:
        return _run(args, out, outs)


def _run(args, out, outs) -> int:
    from ..analysis.runscore import node_value
    from ..analysis.segmentation import check_rolling_radius
    from ..bagio import BagError
    from ..errors import AnalysisError, ConfigurationError, ParameterError
    from ..estimator.offline import estimate_bag

    try:        # replay's check and reason first, then the node's checks of every value
        check_rolling_radius(node_value(args, "rolling_radius_m"))
        params = load_node_params(args.params)
    except (ParameterError, AnalysisError, OSError) as exc:
        return error(PROG, f"parameters: {exc}")
    outs.reserve()
    t0 = time.perf_counter()
    try:
        res = estimate_bag(args.bag, params, outs.path("--out"), namespace=args.namespace,
                           progress=sys.stderr.isatty())
    except BagError as exc:   # the reader's warnings explain it: printed first
        msg = str(exc).replace(outs.path("--out"), f"--out {out}")   # not the temporary name
        return error(PROG, msg, getattr(exc, "warnings", ()))
    except ConfigurationError as exc:
        return error(PROG, f"parameters: {exc}")
    except OSError as exc:
        return error(PROG, f"{args.bag}: {exc}")
    unusable = res.unusable_input()   # e.g. a tractor run without the tractor's params
    if unusable is not None:
        return error(PROG, f"{args.bag}: {unusable}", unusable.warnings)
    if res.log_error:
        return error(PROG, f"--out {out}: cannot write the log: {res.log_error}")
    dt = time.perf_counter() - t0
    for w in res.warnings:
        warn(PROG, w)
    if not args.quiet:
        n_in = sum(res.inputs.values())
        print(f"{PROG}: {args.bag}: {n_in} input messages in {dt:.2f} s "
              f"({n_in / max(dt, 1e-9):,.0f} msg/s) -> {out}")
        for t, n in res.inputs.items():
            print(f"  in  {t}: {n}")
        for t, n in res.outputs.items():
            print(f"  out {t}: {n}")
        if res.core is not None and res.core.model is None:
            print(f"  (no predictions: {res.core.model_error})")
        soil = res.core.soil if res.core is not None else None
        if soil is not None and soil.current is not None:
            print(f"  soil identification: {soil.current.diagnostic()[1]}")
    if args.json:
        with outs.open("--json") as fh:
            json.dump(_document(res, args, out), fh, indent=2)
            fh.write("\n")
    outs.commit()
    return 0


def _document(res, args, out) -> dict:
    """The ``estimate --json`` document (schema ``estimate``, docs/json.md)."""
    core = res.core
    soil = core.soil if core is not None else None
    est = soil.current if soil is not None else None
    ident = None
    if est is not None:
        o = est.optimum
        ident = {"determined": est.determined, "applied": est.applied,
                 "passes_used": est.passes_used, "passes_seen": est.passes_seen,
                 "reason": est.reason, "parameters": est.final_dict(),
                 "optimal_slip": ({"slip": o.slip, "efficiency": o.efficiency}
                                  if o is not None and o.found else None)}
    return json_document("estimate", {
        "bag": str(args.bag), "out": str(out), "namespace": args.namespace,
        "params": args.params, "inputs": dict(res.inputs), "outputs": dict(res.outputs),
        "model_error": (core.model_error or "no model") if core is not None
        and core.model is None else None,
        "soil_identification": ident,
        "position": core.positioning.summary() if core is not None
        and core.positioning is not None else None,
        "warnings": list(res.warnings)})


if __name__ == "__main__":
    sys.exit(main())
