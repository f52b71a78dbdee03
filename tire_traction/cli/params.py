"""``tire-traction params``: every parameter the node and the commands accept, with its type,
default, unit, range and whether it can change live (:mod:`tire_traction.config.catalog`)."""
from __future__ import annotations

import argparse
import sys

from ..config.catalog import GROUPS, markdown_tables, parameter_rows

__all__ = ["main"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="tire-traction params",
                                 description="List the parameters (model, node, vehicle, "
                                             "axles, identification, advice, map, ROS) with "
                                             "units and ranges.")
    ap.add_argument("--group", choices=list(GROUPS), help="only this group")
    ap.add_argument("--markdown", action="store_true",
                    help="the Markdown tables of docs/node.md")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if args.markdown:
        print(markdown_tables(), end="")
        return 0
    for s in parameter_rows():
        if args.group and s.group != args.group:
            continue
        unit = f" [{s.unit}]" if s.unit and s.unit != "-" else ""
        rng = s.range_text(unit=False)
        rng = f"  {rng}" if rng else ""
        live = "" if s.live else "  (restart)"
        default = s.default_value()
        if default is None:
            default = f"unset (= {s.inherits})" if s.inherits else "unset"
        print(f"{s.name:<34} {s.type:<12} {default!s:<14}{unit}{rng}{live}\n"
              f"    {s.description}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
