"""``tire-traction``: one command with subcommands, for people without ROS.

Only argument handling lives in :mod:`tire_traction.cli`; each front end calls the library.

Each subcommand is a module's ``main(argv) -> int``; ROS executables (``ros2 run
tire_traction estimator|replay|play``) call the same functions.
"""
from __future__ import annotations

import importlib
import sys

#: subcommand -> (module, summary)
SUBCOMMANDS = {
    "model": ("tire_traction.cli.model", "contact patch, table 4 and the slip sweep"),
    "replay": ("tire_traction.cli.replay",
               "score a recorded run (rosbag2 / MCAP) against the model"),
    "estimate": ("tire_traction.cli.estimate",
                 "run the estimator over a recorded run, write what the node would log"),
    "estimator": ("tire_traction.estimator.main",
                  "the live rclpy estimator node (--ros-args ...)"),
    "play": ("tire_traction.cli.play", "publish a bag's messages with their recorded timing"),
    "demo": ("tire_traction.cli.demo",
             "the main job: bundled bag -> live estimator -> replay report"),
    "make-bag": ("tire_traction.cli.make_bag", "rebuild a bundled bag (deterministic)"),
    "calibrate": ("tire_traction.cli.calibrate", "fit soil parameters to a recorded run"),
    "params": ("tire_traction.cli.params", "list every parameter with its unit and range"),
    "season": ("tire_traction.cli.season",
               "score every bag of a season (local pool or Dask), cached, with a report"),
    "map": ("tire_traction.cli.map",
            "map a field from runs with GNSS position (GeoJSON, PNG, MCAP)"),
}


def _usage() -> str:
    lines = ["usage: tire-traction SUBCOMMAND [options]   (tire-traction SUBCOMMAND --help)", "",
             "subcommands:"]
    for name, (_module, summary) in SUBCOMMANDS.items():
        lines.append(f"  {name:<10} {summary}")
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"tire-traction: unknown subcommand {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(SUBCOMMANDS[name][0])
    if name == "estimator":
        # rclpy-style main(args): args are the full argv including the program name
        return module.main(["tire-traction estimator", *rest]) or 0
    result = module.main(rest)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
