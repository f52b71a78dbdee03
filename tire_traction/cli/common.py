"""What the command-line front ends share: ROS argument stripping, the run options of
replay / calibrate / estimate, output-path checks, JSON conversion, one-line errors."""
from __future__ import annotations

import argparse
import os
import sys

from ..analysis.runscore import (apply_tractor, jsonable, run_topics, segmentation_config,
                                 tractor_header, tractor_setup)
from ..analysis.runscore import load_node_params
from ..analysis.runscore import load_params as load_model_params

__all__ = ["strip_ros_args", "parse_trim", "add_run_arguments", "segmentation_config",
           "run_topics", "check_outputs", "json_document", "load_node_params", "jsonable",
           "error", "warn", "load_model_params", "given", "vehicle_setup", "vehicle_header"]


def strip_ros_args(argv):
    """Remove ``--ros-args ... [--]`` sections (ROS 2 launch/run conventions)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--ros-args":
            i += 1
            while i < len(argv) and argv[i] != "--":
                i += 1
            i += 1  # skip the closing '--' if present
            continue
        out.append(argv[i])
        i += 1
    return out


def parse_trim(text):
    """``'5'`` or ``'5s'`` -> (5.0 s, 0.0); ``'10%'`` -> (0.0, 0.10 of the pass at each end)."""
    t = str(text).strip()
    try:
        if t.endswith("%"):
            frac = float(t[:-1]) / 100.0
            if not 0 <= frac < 0.5:
                raise ValueError
            return 0.0, frac
        sec = float(t[:-1] if t.endswith("s") else t)
        if not sec >= 0:
            raise ValueError
        return sec, 0.0
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid --trim {text!r}: seconds (e.g. 5 or 5s) or a percentage below 50 "
            "(e.g. 10%)") from None


def add_run_arguments(ap, segmentation: bool = True) -> None:
    """The options that say how a run is read (topics, namespace, joints, rolling radius)
    and, with ``segmentation``, cut into passes (n_i, trim, thresholds)."""
    ap.add_argument("--wheel-topic", default=None,
                    help="JointState [rad/s] or TwistStamped [m/s] (default: wheel_speed_topic "
                         "of --params, else wheel_speed; resolved in --namespace)")
    ap.add_argument("--ground-speed-topic", default=None,
                    help="TwistStamped or Odometry [m/s] (body frame), or "
                         "TwistWithCovarianceStamped (GNSS, ENU: sqrt(x^2 + y^2)) (default: "
                         "ground_speed_topic of --params, else ground_speed)")
    ap.add_argument("--force-topic", default=None,
                    help="WrenchStamped force.x [N] (default: drawbar_force_topic of --params, "
                         "else drawbar_force)")
    ap.add_argument("--namespace", default="", metavar="NS",
                    help="namespace of the relative topic names (default: none, i.e. '/')")
    ap.add_argument("--joint", default=None, metavar="NAME[,NAME]",
                    help="JointState joint(s) of the driven wheel(s); their mean speed is "
                         "used (default: wheel_joint of --params, else every joint, whose "
                         "speeds must agree within 1 %%)")
    ap.add_argument("--rolling-radius", type=float, default=None, metavar="M",
                    help="rolling radius r in s = 1 - v/(omega r) [m] (default: "
                         "rolling_radius_m of --params, else 0.79)")
    if not segmentation:
        return
    ap.add_argument("--windows", type=int, default=9, metavar="N",
                    help="measurements per pass, n_i (default 9)")
    ap.add_argument("--trim", type=parse_trim, default=(5.0, 0.0), metavar="S|P%",
                    help="cut at both ends of each pass: seconds (default 5) or a percentage "
                         "of the pass (e.g. 10%%)")
    ap.add_argument("--force-threshold", type=float, default=500.0, metavar="N",
                    help="plough working at or above this drawbar force [N] (default 500)")
    ap.add_argument("--min-speed", type=float, default=0.2, metavar="M/S",
                    help="tractor moving at or above this ground speed [m/s] (default 0.2)")


def check_outputs(options: dict, force: bool):
    """``options`` {option name: path or None}: an error message if a path exists (without
    ``force``) or two are the same, else None."""
    for opt, p in options.items():
        if p and os.path.exists(p) and not force:
            return f"--{opt} {p} exists (use --force to overwrite)"
    outs = [p for p in options.values() if p]
    if len(set(map(os.path.abspath, outs))) != len(outs):
        return f"{', '.join('--' + o for o in options)} must be different files"
    return None


def json_document(name: str, body: dict) -> dict:
    """The JSON document ``name`` (docs/json.md): ``schema_version`` (from the schema
    ``tire_traction/schemas/<name>.schema.json``) first, then ``body``, made JSON-able
    (:func:`jsonable`: NaN and inf as null)."""
    from ..schemas import stamp
    return jsonable(stamp(name, body))


def error(prog: str, msg, warnings=()) -> int:
    """Print the warnings that explain an error, then ``prog: error: msg``; return 2."""
    for w in warnings:
        warn(prog, w)
    print(f"{prog}: error: {msg}", file=sys.stderr)
    return 2


def warn(prog: str, msg) -> None:
    print(f"{prog}: warning: {msg}", file=sys.stderr)


# ----------------------------------------------------------------------------- tractor level
def given(argv, option) -> bool:
    """Whether ``option`` is on the command line ``argv`` (``--opt V`` or ``--opt=V``)."""
    return any(a == option or a.startswith(option + '=') for a in argv)


def vehicle_setup(args, argv):
    """The tractor level of ``--params`` (docs/tractor.md;
    :func:`tire_traction.analysis.runscore.tractor_setup`): ``None`` for the single-wheel
    case, else a dict with the validated vehicle parameters ``vehicle``, the rear ``joints``,
    the driven axles' ``power_joints``, the rear ``rolling_radius_m``; sets ``args.joint``
    and ``args.rolling_radius`` unless given on the command line.  ParameterError for bad
    vehicle parameters."""
    setup = tractor_setup(args.params)
    apply_tractor(args, setup, [o for o in ('--joint', '--rolling-radius') if given(argv, o)])
    return setup


def vehicle_header(setup, params_path):
    """The report's first line at the tractor level."""
    return tractor_header(setup, params_path)
