#!/usr/bin/env python3
"""The validation numbers of docs/identification.md: the online identifier on synthetic runs
of known soil (tire_traction.synth.soil_runs, the bundled run's noise), many seeds.

    python bench/identification_coverage.py [--seeds 100] [--passes 12,16,20] [--json PATH]

Per soil (SOIL_A, SOIL_B) and pass count: how many final 95 % intervals contain the truth
(each parameter, and both), the error of the optimal slip against the true soil's (max, 95th
percentile, seeds above 0.01), passes set aside as outliers.  ~0.3 s per run.  The fast
version (20 seeds, 20 passes) is test/analysis/test_identification.py.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tire_traction.analysis.advice import optimal_slip  # noqa: E402
from tire_traction.analysis.identification import OnlineIdentifier  # noqa: E402
from tire_traction.config import build_model, defaults  # noqa: E402
from tire_traction.synth.soil_runs import SOIL_A, SOIL_B, soil_run  # noqa: E402


def coverage(truth, seeds, passes, settings=None):
    p = defaults()
    p.update(truth)
    s_true = optimal_slip(build_model(p)).slip
    cov = dict.fromkeys(truth, 0)
    joint = det = rejected = 0
    errs = []
    for seed in range(seeds):
        ident = OnlineIdentifier(defaults(), dict({"identify.window_s": 7200.0},
                                                  **(settings or {})))
        ident.extend(*soil_run(truth, seed=seed, passes=passes).samples())
        est = ident.finish()
        det += est.determined
        rejected += len(est.rejected)
        inside = True
        for n, v in truth.items():
            lo, hi = est.parameters[n].ci95
            ok = lo <= v <= hi
            cov[n] += ok
            inside &= ok
        joint += inside
        errs.append(abs(est.optimum.slip - s_true))
    e = np.array(errs)
    return {"seeds": seeds, "passes": passes, "truth": dict(truth), "covered": cov,
            "covered_both": joint, "determined": det, "rejected_passes": rejected,
            "optimal_slip_true": s_true, "optimal_slip_error_max": float(e.max()),
            "optimal_slip_error_p95": float(np.percentile(e, 95)),
            "seeds_optimal_slip_error_above_0.01": int((e > 0.01).sum())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--passes", default="12,16,20")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    for passes in (int(x) for x in args.passes.split(",")):
        for name, truth in (("A", SOIL_A), ("B", SOIL_B)):
            t0 = time.perf_counter()
            r = coverage(truth, args.seeds, passes)
            r["soil"] = name
            rows.append(r)
            print(f"soil {name} {truth}, {passes} passes, {args.seeds} seeds: covered "
                  f"{r['covered']} (both {r['covered_both']}), optimal slip error max "
                  f"{r['optimal_slip_error_max']:.4f} p95 {r['optimal_slip_error_p95']:.4f}, "
                  f"> 0.01 in {r['seeds_optimal_slip_error_above_0.01']}, outliers "
                  f"{r['rejected_passes']} ({time.perf_counter() - t0:.0f} s)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
