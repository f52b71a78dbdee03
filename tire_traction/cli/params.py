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
                                             "identification) with units and ranges.")
    ap.add_argument("--group", choices=list(GROUPS), help="only this group")
    ap.add_argument("--markdown", action="store_true",
                    help="the Markdown tables of docs/node.md")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if args.markdown:
        print(markdown_tables(), end="")
        return 0
    for r in parameter_rows():
        if args.group and r.group != args.group:
            continue
        unit = f" [{r.unit}]" if r.unit else ""
        rng = f"  {r.range}" if r.range else ""
        live = "" if r.live else "  (restart)"
        print(f"{r.name:<34} {r.type:<12} {r.default!s:<14}{unit}{rng}{live}\n"
              f"    {r.description}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
