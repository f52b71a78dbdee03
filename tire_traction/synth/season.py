"""A SYNTHETIC season: small runs of two tractors on two fields over a few days, for
``tire-traction season`` (docs/season.md), its tests, ``make run-season`` and the benchmarks.
Nothing in it is measured data.

``tire-traction make-bag --kind season OUT [--seed 24] [--days 2]`` writes ``OUT/<field>/
<tractor>_day<N>/`` rosbag2 directories (MCAP, zstd), each with ``field``, ``tractor`` and
``day`` in metadata.yaml's ``custom_data`` (what ``ros2 bag record --custom-data KEY=VALUE``
writes; the season groups its runs by them).

* fields (:data:`FIELDS`): ``north`` (c = 12 kPa, K = 0.03 m) and ``south`` (c = 40 kPa,
  K = 0.07 m), the validation soils of :mod:`tire_traction.synth.soil_runs`;
* tractors (:data:`TRACTORS`): ``u650``, the single driven wheel of the paper's test
  (:func:`tire_traction.synth.soil_runs.soil_run`: the package defaults over the field's soil,
  :data:`U650_PASSES` passes over 6-30 % slip), scored with the default parameters; and
  ``mfwd``, the MFWD tractor of :mod:`tire_traction.synth.mfwd` on the field's soil
  (rear-slip targets :data:`MFWD_SLIPS`), scored with ``config/mfwd_tractor.yaml``
  (``vehicle.kind: tractor``);
* sample rates :data:`RATES_HZ` (lower than the bundled runs', to keep the bags small).
"""
from __future__ import annotations

from pathlib import Path
from typing import List

from . import mfwd
from .plowing import write_bag as write_plowing_bag
from .soil_runs import SOIL_A, SOIL_B, soil_run

__all__ = ["FIELDS", "TRACTORS", "U650_PASSES", "MFWD_SLIPS", "RATES_HZ", "SEED",
           "write_season"]

#: field -> its soil (paper units)
FIELDS = {"north": dict(SOIL_A), "south": dict(SOIL_B)}
#: tractor -> what it is
TRACTORS = {"u650": "single driven wheel (the paper's U650 test rig), default parameters",
            "mfwd": "MFWD tractor, four wheel joints (config/mfwd_tractor.yaml)"}
U650_PASSES = 5
MFWD_SLIPS = (0.05, 0.10, 0.15, 0.20)
RATES_HZ = {"force": 20.0, "wheel": 20.0, "ground": 10.0}
SEED = 24


def write_season(out_dir, days: int = 2, seed: int = SEED) -> List[Path]:
    """Write the season into the new directory ``out_dir``: for each day, field and tractor
    one run; returns the bag directories in the order written (deterministic for a seed)."""
    out = Path(out_dir)
    out.mkdir(parents=True)
    bags = []
    for day in range(1, int(days) + 1):
        for fi, (field, soil) in enumerate(FIELDS.items()):
            for ti, tractor in enumerate(TRACTORS):
                s = int(seed) * 1000 + day * 100 + fi * 10 + ti
                bag = out / field / f"{tractor}_day{day}"
                bag.parent.mkdir(parents=True, exist_ok=True)
                custom = {"field": field, "tractor": tractor, "day": str(day)}
                if tractor == "u650":
                    run = soil_run(soil, seed=s, passes=U650_PASSES, rates=RATES_HZ)
                    write_plowing_bag(run.plowing_run(), bag, custom)
                else:
                    run = mfwd.build_run(s, soil=soil, slips=MFWD_SLIPS, rates=RATES_HZ)
                    mfwd.write_bag(run, bag, custom)
                bags.append(bag)
    return bags
