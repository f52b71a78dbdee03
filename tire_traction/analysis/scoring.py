"""Score a segmented run against models: the points of table 2 with each model's prediction,
and the Schunn-Wallach measures of table 5 (net traction and, with torque, efficiency).

``models`` is any ``{name: model}`` whose models have ``net_traction(slip)`` and
``efficiency(slip)`` (the wheel models of :mod:`tire_traction.model`, or a tractor).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional

import numpy as np

from .metrics import GoodnessOfFit, goodness_of_fit
from .segmentation import SegmentationResult

__all__ = ["ScoredPoint", "EfficiencyPoint", "Score", "score"]


@dataclass
class ScoredPoint:
    """One experimental point (a pass) and the predictions at its slip (SI units)."""

    pass_number: int                 #: 1-based pass number in the run
    slip: float                      #: [-]
    measured_net_traction_n: float   #: [N] mean of the n_i window means
    standard_error_n: float          #: [N]
    ci95_halfwidth_n: float          #: [N] t(0.975, n_i - 1) SE
    n: int                           #: n_i
    predicted_net_traction_n: Dict[str, float] = field(default_factory=dict)   #: [N]


@dataclass
class EfficiencyPoint:
    """One point's measured traction efficiency (needs torque) and the predictions."""

    pass_number: int
    slip: float
    measured_efficiency: float       #: [-]
    standard_error: float            #: [-]
    ci95_halfwidth: float            #: [-]
    n: int
    predicted_efficiency: Dict[str, float] = field(default_factory=dict)


@dataclass
class Score:
    """What :func:`score` returns: the layout of tables 2 and 5."""

    points: List[ScoredPoint]
    metrics: Dict[str, GoodnessOfFit]                    #: net traction, [N] for MAD/RMSD
    efficiency_points: Optional[List[EfficiencyPoint]] = None
    efficiency_metrics: Optional[Dict[str, GoodnessOfFit]] = None

    @property
    def models(self) -> List[str]:
        return list(self.metrics)

    def as_json(self) -> dict:
        """The scores in the JSON layout of ``tire-traction replay --json`` (docs/json.md):
        ``points`` (``pass``, ``slip``, ``measured_net_traction_n``, ...), ``metrics``
        (``{model: {r2, pw95ci_percent, mad_n, rmsd_n, msad, rmssd, points, undefined}}``,
        MAD and RMSD in N) and, with torque, ``efficiency`` (``points``, ``metrics`` with
        ``mad`` and ``rmsd`` as efficiency ratios)."""
        doc = {"points": [_point_json(p) for p in self.points],
               "metrics": {k: g.as_json("n") for k, g in self.metrics.items()}}
        if self.efficiency_points is not None:
            doc["efficiency"] = {
                "points": [_point_json(p) for p in self.efficiency_points],
                "metrics": {k: g.as_json() for k, g in self.efficiency_metrics.items()}}
        return doc


def _point_json(point) -> dict:
    """A point as JSON: its fields, ``pass_number`` written ``pass`` (as in ``passes``)."""
    d = dataclasses.asdict(point)
    return {"pass": d.pop("pass_number"), **d}


def score(seg: SegmentationResult, models: Mapping[str, object]) -> Score:
    """Predictions and Schunn-Wallach measures for the usable points of a segmented run."""
    pts = seg.points
    slip = np.array([p.slip for p in pts], dtype=float)
    meas = np.array([p.measured_net_traction_n for p in pts], dtype=float)
    se = np.array([p.standard_error_n for p in pts], dtype=float)
    n = np.array([p.n for p in pts], dtype=float)
    pred = {k: np.asarray(m.net_traction(slip), dtype=float) for k, m in models.items()}
    mets = {k: goodness_of_fit(pr, meas, se, n) for k, pr in pred.items()} if pts else {}
    points = [ScoredPoint(p.index + 1, float(p.slip), float(p.measured_net_traction_n),
                          float(p.standard_error_n), float(p.ci95_halfwidth_n), int(p.n),
                          {k: float(v[i]) for k, v in pred.items()})
              for i, p in enumerate(pts)]
    out = Score(points, mets)
    if seg.has_torque:
        ok = [i for i, p in enumerate(pts) if math.isfinite(p.efficiency)
              and p.efficiency_standard_error > 0]
        e_slip = slip[ok]
        e_meas = np.array([pts[i].efficiency for i in ok], dtype=float)
        e_se = np.array([pts[i].efficiency_standard_error for i in ok], dtype=float)
        e_pred = {k: np.asarray(m.efficiency(e_slip), dtype=float) for k, m in models.items()}
        out.efficiency_metrics = ({k: goodness_of_fit(pr, e_meas, e_se, n[ok])
                                   for k, pr in e_pred.items()} if ok else {})
        out.efficiency_points = [
            EfficiencyPoint(pts[i].index + 1, float(slip[i]), float(pts[i].efficiency),
                            float(pts[i].efficiency_standard_error),
                            float(pts[i].efficiency_ci95_halfwidth), int(pts[i].n),
                            {k: float(v[j]) for k, v in e_pred.items()})
            for j, i in enumerate(ok)]
    return out
