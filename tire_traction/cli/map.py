"""``tire-traction map BAG [BAG ...] [--params FILE] [--cell-m 25] [--out DIR] [--force]``:
a field map of draft, slip, prediction residual and soil from runs with GNSS position
(:mod:`tire_traction.field`, docs/field.md).

Writes ``DIR/map.geojson`` (RFC 7946), ``DIR/map.png`` and ``DIR/map.mcap`` (Foxglove
``foxglove.GeoJSON`` channels).  Topics and ``map.parameters`` come from ``--params`` (a
node params file), the flags overriding them.  Exit 0 when the map was written (also when
every cell stays undetermined: it says so); 2 for bad input (no position topic -- the bags'
topics are named --, a position that never has a fix, a missing input topic, bad
parameters, an output that exists without ``--force``, an output that is an input or a
symbolic link, a ``--cell-m`` outside [0.5, 10000] m).  The three files are one call's
outputs (:class:`~tire_traction.cli.common.Outputs`): checked and given temporary names
before anything is computed, moved into place together at the end; SIGINT / SIGTERM leave
what was there (exit 130 / 143).
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from .common import (ArgumentParser, Number, OutputError, Outputs, add_number, command, error,
                     load_node_params, strip_ros_args, warn)
from ..field.render import OUTPUT_NAMES, write_files

__all__ = ["main"]

PROG = "tire-traction map"
#: ``--cell-m`` [m]: from half a metre (about a tyre's contact length and the accuracy of a
#: good GNSS fix; smaller cells hold less than one footprint) to 10 km (larger than any
#: field; a cell must stay small against its UTM zone, 6 degrees ~ 670 km wide)
CELL_M = Number(float, 0.5, 10000.0, unit="[m]")


def _parser():
    ap = ArgumentParser(
        prog=PROG,
        description="Map a field from runs with GNSS position: per square cell the samples, "
                    "mean slip, measured and predicted net traction, their residual, the "
                    "tractive efficiency and the soil identified from the cell's own data. "
                    "See docs/field.md.")
    ap.add_argument("bags", nargs="+", metavar="BAG",
                    help="rosbag2 directories or .mcap files of the same field")
    ap.add_argument("--params", metavar="FILE",
                    help="ROS 2 params YAML of the node (topics, position_topic, "
                         "map.parameters, the model)")
    add_number(ap, "--cell-m", type=CELL_M, default=25.0, metavar="M",
               help="cell size [m] (default 25)")
    ap.add_argument("--out", metavar="DIR",
                    help="output directory (default ./<first bag name>_map)")
    ap.add_argument("--namespace", default="", metavar="NS",
                    help="namespace of the relative topic names (default: none)")
    for flag, name in (("--wheel-topic", "wheel_speed_topic"),
                       ("--ground-speed-topic", "ground_speed_topic"),
                       ("--force-topic", "drawbar_force_topic"),
                       ("--position-topic", "position_topic")):
        ap.add_argument(flag, dest=name, default=None, metavar="TOPIC",
                        help=f"overrides {name} of --params")
    ap.add_argument("--force", action="store_true", help="replace existing map files")
    ap.add_argument("--quiet", action="store_true", help="no summary")
    return ap


def _outputs(args, out: Path) -> Outputs:
    """The three files as one call's outputs (inputs: every BAG and --params), checked.  A
    DIR that does not exist is a fresh directory: created at reserving, removed again unless
    the call ends normally."""
    if os.path.islink(out):
        raise OutputError(f"--out {out} is a symbolic link (to {os.readlink(out)}): give the "
                          "real directory")
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is a file, not a directory")
    inputs = {"BAG" if i == 0 else f"BAG #{i + 1}": b for i, b in enumerate(args.bags)}
    inputs["--params"] = args.params
    outs = Outputs(args.force, inputs)
    if out.is_dir():
        for name in OUTPUT_NAMES:
            outs.file(f"--out ({name})", out / name)
    else:
        outs.directory("--out", out, fresh=True)
    outs.check()
    return outs


def _write(fmap, outs: Outputs) -> None:
    """Each file to its temporary name (in the fresh directory: to its place there)."""
    for name in OUTPUT_NAMES:
        opt = "--out" if "--out" in outs else f"--out ({name})"
        with outs.writing(opt) as p:
            write_files(fmap, {name: os.path.join(p, name) if opt == "--out" else p})


@command(PROG)
def main(argv=None) -> int:
    argv = strip_ros_args(list(sys.argv[1:] if argv is None else argv))
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    out = Path(args.out or f"{Path(args.bags[0]).resolve().name}_map")
    outs = _outputs(args, out)
    with outs:
        return _run(args, out, outs)


def _run(args, out: Path, outs: Outputs) -> int:
    from ..bagio import BagError
    from ..errors import ConfigurationError, FieldError, ParameterError
    from ..field import build_field_map, map_parameters

    try:
        params = load_node_params(args.params, {
            k: getattr(args, k) for k in ("wheel_speed_topic", "ground_speed_topic",
                                          "drawbar_force_topic", "position_topic")
            if getattr(args, k) is not None})
        map_parameters(params)
    except (ParameterError, OSError) as exc:
        return error(PROG, f"parameters: {exc}")
    outs.reserve()
    t0 = time.perf_counter()
    try:
        fmap = build_field_map(args.bags, params, args.cell_m, progress=sys.stderr.isatty(),
                               namespace=args.namespace)
    except (FieldError, BagError) as exc:
        return error(PROG, exc, getattr(exc, "warnings", ()))
    except (ConfigurationError, ParameterError) as exc:
        return error(PROG, f"parameters: {exc}")
    except OSError as exc:
        return error(PROG, str(exc))
    _write(fmap, outs)
    outs.commit()
    paths = [str(out / name) for name in OUTPUT_NAMES]
    dt = time.perf_counter() - t0
    for w in fmap.warnings:
        warn(PROG, w)
    n, nd = len(fmap.cells), fmap.determined_cells
    if not args.quiet:
        g = fmap.grid
        print(f"{PROG}: {len(args.bags)} bag(s), {sum(b.mapped for b in fmap.bags)} mapped "
              f"estimates in {n} cell(s) of {g.cell_m:g} m (UTM zone {g.zone}, EPSG:"
              f"{g.epsg}) in {dt:.2f} s ({n / max(dt, 1e-9):.1f} cells/s)")
        for b in fmap.bags:
            print(f"  {b.path}: {b.estimates} estimates, {b.positioned} with a position, "
                  f"{b.mapped} in {b.passes} pass(es); {b.fixes} fixes, {b.no_fix} without "
                  "fix ignored")
        name = fmap.parameters[0]
        print(f"  {'cell':>14} {'n':>5} {'slip %':>7} {'meas kN':>8} {'pred kN':>8} "
              f"{'resid kN':>8}  {name}")
        for c in fmap.cells:
            sv = c.soil[name]
            val = (f"{sv.value:.4g} [{sv.ci95[0]:.4g}, {sv.ci95[1]:.4g}]" if sv.determined
                   else f"undetermined: {c.reason}")
            print(f"  {c.column:>7},{c.row:<6} {c.samples:>5} {c.slip_mean * 100:7.2f} "
                  f"{c.measured_net_traction_n / 1e3:8.3f} "
                  f"{c.predicted_net_traction_n / 1e3:8.3f} {c.residual_n / 1e3:8.3f}  {val}")
        for p in paths:
            print(f"  wrote {p}")
    if n and not nd:
        warn(PROG, f"every one of the {n} cells stayed undetermined: "
                   f"{fmap.cells[0].reason}")
    elif not n:
        warn(PROG, "no cell: no estimate with a position lies in a pass")
    return 0


if __name__ == "__main__":
    sys.exit(main())
