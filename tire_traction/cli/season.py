"""``tire-traction season PATH [PATH ...]`` / ``ros2 run tire_traction season``: every bag
under the paths scored as the single-bag commands score it, on a local process pool or a
Dask cluster, cached per bag, summarised per field and per tractor (docs/season.md).

Exit codes: 0 every bag scored; 1 some failed (listed on stderr; the others are scored and
written); 2 usage error (no bag found, a path that does not exist, bad parameters or
options, an ``--out`` that is not a season directory, a scheduler that cannot be reached);
130 interrupted (every finished bag is cached: the same command resumes).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from .common import (ArgumentParser, Number, Outputs, OutputError, add_number,
                     add_run_arguments, error, given, jsonable, load_model_params,
                     segmentation_config, strip_ros_args, warn)

__all__ = ["main"]

PROG = "tire-traction season"
_RUN_OPTIONS = ("wheel_topic", "ground_speed_topic", "force_topic", "namespace", "joint",
                "rolling_radius", "windows", "trim", "force_threshold", "min_speed")


def _parser():
    ap = ArgumentParser(
        prog=PROG,
        description="Score every bag under the paths (rosbag2 directories, bare .mcap/.db3) "
                    "as replay and calibrate score one, on a local process pool or a Dask "
                    "cluster; results cached per bag in --out; writes season.json, "
                    "season.csv and report.html there. See docs/season.md.")
    ap.add_argument("paths", nargs="+", metavar="PATH",
                    help="bag directories, bag files, or directories to search for bags")
    ap.add_argument("--params", metavar="FILE",
                    help="ROS 2 params YAML for every bag (with vehicle.kind: tractor: the "
                         "tractor level, as in replay)")
    ap.add_argument("--tractor-params", action="append", default=[], metavar="NAME=FILE",
                    help="params YAML for the bags whose custom_data says tractor: NAME "
                         "(instead of --params); repeatable")
    ap.add_argument("--models", default="constant,elliptic",
                    help="model kinds to score, as replay's --models (default "
                         "constant,elliptic)")
    ap.add_argument("--calibrate", default="elliptic", metavar="MODEL|none",
                    help="model kind calibrated on each run with enough passes, as "
                         "calibrate's --model (default elliptic; none: no calibration)")
    ap.add_argument("--no-map", action="store_true",
                    help="no field maps (default: a map for every bag with a position)")
    add_number(ap, "--jobs", type=Number(int, 1, 256), default=None, metavar="N",
               help="local worker processes (default: the cores; 1: in this process)")
    ap.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="score on this running Dask distributed scheduler instead (its "
                         "workers read the bags at the same paths: a shared filesystem)")
    add_number(ap, "--scheduler-timeout", type=Number(float, 0, 3600, lo_open=True, unit="s"),
               default=10.0, metavar="S",
               help="give up connecting to --scheduler after S seconds (default 10)")
    ap.add_argument("--out", default="season_out", metavar="DIR",
                    help="output and cache directory (default season_out)")
    add_number(ap, "--report-plots", type=Number(int, 0, 100000), default=200, metavar="N",
               help="draw the fig. 6 / efficiency plots of at most N runs in "
                    "report.html (default 200; the rest are in season.json)")
    add_run_arguments(ap)
    return ap


def _check_out(out: Path):
    """An error message if ``out`` cannot be the season's directory, else None."""
    if out.exists() and not out.is_dir():
        return f"--out {out} exists and is not a directory"
    if (out / "metadata.yaml").exists():
        return f"--out {out} is a rosbag2 bag (it has a metadata.yaml)"
    if out.is_dir() and any(out.iterdir()) and not (out / "cache").is_dir() \
            and not (out / "season.json").exists():
        return (f"--out {out} exists and is not a season directory (no cache/ or "
                "season.json in it): choose a new or a season directory")
    return None


def _params_of(args):
    """({tractor: file}, error or None)."""
    out = {}
    for item in args.tractor_params:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            return None, f"--tractor-params {item!r}: expected NAME=FILE"
        out[name] = path
    return out, None


def main(argv=None) -> int:
    argv = strip_ros_args(list(sys.argv[1:] if argv is None else argv))
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)

    from tire_traction import __version__
    from tire_traction.analysis.runscore import parse_models, tractor_setup
    from tire_traction.errors import AnalysisError, ModelError, ParameterError
    from tire_traction.model import MODEL_KINDS
    from tire_traction.season import BagTask, ResultCache, cache_key, discover
    from tire_traction.season.engine import SchedulerError, default_jobs, open_client
    from tire_traction.season.work import file_digest

    jobs = default_jobs() if args.jobs is None else args.jobs
    if args.scheduler and "://" not in args.scheduler:
        return error(PROG, f"--scheduler {args.scheduler}: expected tcp://HOST:PORT")
    calibrate = None if args.calibrate == "none" else args.calibrate
    if calibrate is not None and calibrate not in MODEL_KINDS:
        return error(PROG, f"--calibrate {args.calibrate}: choose from "
                           f"{', '.join(MODEL_KINDS)} or none")
    tractor_params, bad = _params_of(args)
    if bad:
        return error(PROG, bad)
    try:
        kinds = parse_models(args.models)
    except ModelError as exc:
        return error(PROG, exc)
    files = {None: args.params, **tractor_params}
    digests = {}
    for name, path in files.items():
        opt = "--params" if name is None else f"--tractor-params {name}"
        try:
            load_model_params(path)
            tractor_setup(path)
            digests[path] = file_digest(path)
        except (ParameterError, OSError) as exc:
            return error(PROG, f"{opt}: parameters: {exc}")
    try:
        segmentation_config(args)
    except AnalysisError as exc:
        return error(PROG, exc)
    out = Path(args.out)
    bad = _check_out(out)
    if bad:
        return error(PROG, bad)
    try:
        entries = discover(args.paths, skip=out)
    except FileNotFoundError as exc:
        return error(PROG, exc)
    if not entries:
        return error(PROG, f"no bag (rosbag2 directory, .mcap or .db3) under "
                           f"{', '.join(args.paths)}")

    ro = out.resolve()
    for e in entries:               # checked before DIR is created: no input is touched
        b = Path(e.path)
        if ro == b or b in ro.parents:
            return error(PROG, f"--out {out} is inside the input bag {e.path}: outputs go "
                               "elsewhere")
    options = {k: getattr(args, k) for k in _RUN_OPTIONS}
    gvn = tuple(o for o in ("--joint", "--rolling-radius") if given(argv, o))
    cache = ResultCache(out)
    runs = [None] * len(entries)
    todo, keys = [], []
    for i, e in enumerate(entries):
        params = tractor_params.get(e.tractor, args.params)
        task = BagTask(bag=e.path, params=params, params_digest=digests[params],
                       models=tuple(kinds), calibrate=calibrate, options=options, given=gvn,
                       field_map=not args.no_map, labels=dict(e.labels))
        key = cache_key(e, task)
        keys.append(key)
        head = {"bag": e.path, "field": e.field, "tractor": e.tractor, "day": e.day,
                "params": params}
        hit = cache.get(key)
        if hit is not None:
            hit.pop("key", None)
            runs[i] = {**head, "cached": True, **hit}
        else:
            runs[i] = head
            todo.append((i, task))

    client = None
    if args.scheduler and todo:
        try:
            client = open_client(args.scheduler, args.scheduler_timeout)
        except SchedulerError as exc:
            return error(PROG, exc)
    out.mkdir(parents=True, exist_ok=True)
    # the three files by the commands' output rule (cli.common.Outputs): none may be a bag
    # or a params file of the call, each written under a temporary name, moved at the end
    outs = Outputs(True, {**{f"bag {e.path}": e.path for e in entries},
                          **{("--params" if n is None else f"--tractor-params {n}"): f
                             for n, f in files.items()}})
    for name in ("season.json", "season.csv", "report.html"):
        outs.file(name, out / name)
    try:
        outs.prepare()
    except OutputError as exc:
        outs.discard()
        return error(PROG, exc)
    try:
        return _score_and_write(args, out, outs, entries, runs, todo, keys, cache, client,
                                jobs, meta={
                                    "generated_by": {"package": "tire_traction",
                                                     "version": __version__},
                                    "paths": list(args.paths), "out": str(out),
                                    "params": args.params, "tractor_params": tractor_params,
                                    "models": kinds, "calibrate": calibrate,
                                    "options": jsonable(options), "jobs": jobs,
                                    "scheduler": args.scheduler})
    finally:
        outs.discard()


def _score_and_write(args, out, outs, entries, runs, todo, keys, cache, client, jobs,
                     meta) -> int:
    from tire_traction.season import season_document
    from tire_traction.season.engine import run_season
    from tire_traction.season.report import render_report
    from tire_traction.season.summary import csv_text
    from tqdm import tqdm
    bar = tqdm(total=len(entries), initial=len(entries) - len(todo), unit="bag",
               desc="season", file=sys.stderr, dynamic_ncols=True)

    def on_result(i, result):
        result = jsonable(result)
        cache.put(keys[i], result)
        result.pop("transient", None)
        runs[i] = {**runs[i], "cached": False, **result}
        bar.update(1)

    try:
        run_season(todo, on_result, jobs=jobs, client=client)
    except KeyboardInterrupt:
        bar.close()
        done = sum(1 for r in runs if "status" in r)
        print(f"{PROG}: interrupted: {done} of {len(runs)} bag(s) scored and cached in "
              f"{out}/cache; the same command resumes", file=sys.stderr)
        return 130
    finally:
        if client is not None:
            client.close(timeout=args.scheduler_timeout)
    bar.close()

    doc = season_document(runs, meta)
    try:
        outs.write_text("season.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")
        outs.write_text("season.csv", csv_text(doc))
        outs.write_text("report.html", render_report(doc, args.report_plots))
        outs.commit()
    except OutputError as exc:
        return error(PROG, exc)
    failed = [r for r in runs if r["status"] != "ok"]
    for r in runs:
        for w in r.get("warnings") or ():
            if r["status"] == "ok" and not r.get("cached"):
                warn(PROG, f"{r['bag']}: {w}")
    print(f"{PROG}: {len(runs)} bag(s): {doc['scored']} scored ({doc['cached']} from the "
          f"cache), {len(failed)} failed; wrote {out / 'season.json'}, "
          f"{out / 'season.csv'}, {out / 'report.html'}")
    for r in failed:
        print(f"{PROG}: failed: {r['bag']}: {r['error']}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
