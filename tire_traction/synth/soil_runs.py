"""Synthetic plowing runs on a soil with known values: the validation input of the online
identification (:mod:`tire_traction.analysis.identification`, docs/identification.md).

The time line, sensors and noise are those of the bundled run's synthesiser
(:mod:`tire_traction.synth.plowing`, bags/README.md): ~60 m passes at 1.4-1.95 m/s (slower
at heavier settings), plough lowering (3 s) and lifting (2 s) ramps, headland turns of
~22 s with the plough lifted (force ~0 +- 35 N, ~1 m/s, 3 % slip; one 8 s stop after the
fourth pass), within-pass slip fluctuation AR(1) +-1.2 points (tau 1.5 s), speed fluctuation
AR(1) +-1.5 % (tau 3 s) seen independently by the radar and the wheel, radar noise
0.02 m/s, encoder noise 0.4 %, load-cell noise 35 N, draft fluctuation AR(1) +-8 %
(tau 0.6 s).  What differs: the drawbar force is the *model's* net traction at the wheel's
actual slip (the known soil's curve), not table 2's numbers, times the draft fluctuation; and
a second draft variation (AR(1) +-``slow_draft`` = 12 %, tau ``slow_tau_s`` = 1.5 s: clods,
depth changes) is added so that the passes' standard errors are those of the paper's table 2
(median 3.1 % of the mean; the 0.6 s fluctuation alone gives ~1.3 %), with window means
nearly independent, as the bundled run's nine window values are.

``soil_run(truth, seed=...)`` returns arrays (no bag needed); :meth:`SoilRun.samples` merges
them in arrival order for :meth:`OnlineIdentifier.extend`; :meth:`SoilRun.plowing_run`
gives the dict :func:`tire_traction.synth.plowing.write_bag` writes as a rosbag2.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, Optional, Sequence

import numpy as np

from ..analysis.identification import fit_kind
from ..analysis.segmentation import FORCE, GROUND, WHEEL
from ..config import build_model, defaults, validate
from .noise import ar1_noise
from .plowing import JOINT_NAME, RATES_HZ, ROLLING_RADIUS_M, START_NS

__all__ = ["SoilRun", "soil_run", "SOIL_A", "SOIL_B", "SOIL_CI", "JOINT_NAME"]

#: validation soils, away from the defaults (c = 25 kPa, K = 0.05 m, CI = 970 kPa)
SOIL_A = {"soil.cohesion_kpa": 12.0, "soil.shear_modulus_m": 0.03}
SOIL_B = {"soil.cohesion_kpa": 40.0, "soil.shear_modulus_m": 0.07}
SOIL_CI = {"soil.cone_index_kpa": 450.0, "model.kind": "brixius"}


@dataclass
class SoilRun:
    """A synthetic run: per signal header stamps [ns] and values (SI)."""

    force_t: np.ndarray
    force_n: np.ndarray             #: [N]
    ground_t: np.ndarray
    ground_m_s: np.ndarray          #: [m/s]
    wheel_t: np.ndarray
    wheel_rad_s: np.ndarray         #: [rad/s]
    wheel_position_rad: np.ndarray
    params: Dict[str, Any]          #: the full parameter set the force was made with
    truth: Dict[str, float]         #: the values that differ from the defaults
    slips: np.ndarray               #: target slip of each pass, in driving order [-]
    phases: list = field(default_factory=list)
    seed: int = 0

    def samples(self, latency: bool = True):
        """(codes, stamps, values) of the three signals merged in arrival order: header
        stamp plus a seeded 1-4 ms transport delay (as the bundled bag's log times), or the
        stamp itself (``latency=False``)."""
        codes = np.concatenate([np.full(self.force_t.size, FORCE, np.int8),
                                np.full(self.ground_t.size, GROUND, np.int8),
                                np.full(self.wheel_t.size, WHEEL, np.int8)])
        stamps = np.concatenate([self.force_t, self.ground_t, self.wheel_t])
        values = np.concatenate([self.force_n, self.ground_m_s, self.wheel_rad_s])
        key = stamps
        if latency:
            rng = np.random.default_rng([self.seed, 7])
            key = stamps + rng.integers(1_000_000, 4_000_000, stamps.size)
        order = np.argsort(key, kind="stable")
        return codes[order], stamps[order], values[order]

    def plowing_run(self) -> dict:
        """The run as :func:`tire_traction.synth.plowing.write_bag` takes it."""
        rng = np.random.default_rng([self.seed, 8])
        def lat(n):
            return rng.integers(1_000_000, 4_000_000, n)
        return {"force": {"t": self.force_t, "log": self.force_t + lat(self.force_t.size),
                          "value": self.force_n},
                "ground": {"t": self.ground_t, "log": self.ground_t + lat(self.ground_t.size),
                           "value": self.ground_m_s},
                "wheel": {"t": self.wheel_t, "log": self.wheel_t + lat(self.wheel_t.size),
                          "value": self.wheel_rad_s, "position": self.wheel_position_rad}}


def _profile(rng, slips: Sequence[float]):
    """Phases (turns and passes) with start/end [s], speed [m/s] and target slip."""
    phases = [{"kind": "turn", "t0": 0.0, "t1": 12.0, "v": 1.1, "stop": False}]
    t = 12.0
    for i, s in enumerate(slips):
        v = 1.95 - 0.025 * (s * 100 - 6) + rng.uniform(-0.03, 0.03)
        v = max(v, 1.2)
        dur = 60.0 / v + rng.uniform(-4, 4) + 14.0
        phases.append({"kind": "pass", "t0": t, "t1": t + dur, "v": v, "slip": float(s),
                       "index": i})
        t += dur
        turn = 22.0 + rng.uniform(-3, 3) + (10.0 if i == 3 else 0.0)
        phases.append({"kind": "turn", "t0": t, "t1": t + turn, "v": 1.0, "stop": i == 3})
        t += turn
    return phases, t


def soil_run(truth: Mapping[str, Any], *, seed: int = 0, passes: int = 12,
             slips: Optional[Sequence[float]] = None, slip_range=(0.06, 0.30),
             base: Optional[Mapping[str, Any]] = None, rates: Optional[Mapping[str, float]] = None,
             slow_draft: float = 0.12, slow_tau_s: float = 1.5, speed_noise: float = 0.015,
             slip_noise: float = 0.012, shuffle: bool = True) -> SoilRun:
    """A run on the soil ``truth`` (paper-unit parameter values over ``base``, default the
    paper's set): ``passes`` passes at slips evenly spread over ``slip_range`` [-] (table 2's
    6-30 %, driven in a seeded random order with ``shuffle``), or at ``slips``.  The force is
    the net traction of the model ``truth`` / ``base`` names (``model.kind``) at the actual
    slip.  Keep the lightest pass's pull well above the segmentation's force threshold
    (500 N): a pull within ~2x of it dips below and the pass is split or cut, keeping its
    heavier parts.  ``speed_noise`` (0.015), ``slip_noise`` (0.012), ``slow_draft`` (0.12)
    and ``slow_tau_s`` (1.5 s) are the noise amplitudes above (0 switches one off).
    Deterministic for a seed."""
    p = dict(defaults() if base is None else base)
    p.update(truth)
    p = validate(p)
    model = build_model(p, fit_kind(p))
    rng = np.random.default_rng([seed, 650])
    if slips is None:
        slips = np.linspace(slip_range[0], slip_range[1], passes)
        if shuffle:
            slips = rng.permutation(slips)
    slips = np.asarray(slips, dtype=float)
    phases, t_end = _profile(rng, slips)
    rates = dict(RATES_HZ if rates is None else rates)
    r = ROLLING_RADIUS_M

    def grid(rate):
        return np.arange(int(t_end * rate)) / rate

    def profile(tt):
        """speed [m/s], slip [-], draft ramp [0..1] and working flag on a time base."""
        v = np.zeros_like(tt)
        s = np.zeros_like(tt)
        ramp = np.zeros_like(tt)
        for ph in phases:
            m = (tt >= ph["t0"]) & (tt < ph["t1"])
            x = tt[m] - ph["t0"]
            d = ph["t1"] - ph["t0"]
            if ph["kind"] == "pass":
                rmp = np.minimum(np.clip(x / 3.0, 0, 1), np.clip((d - x) / 2.0, 0, 1))
                v[m] = 1.0 + (ph["v"] - 1.0) * np.clip(x / 4.0, 0, 1)
                s[m] = 0.03 + (ph["slip"] - 0.03) * rmp
                ramp[m] = rmp
            else:
                vt = np.full(x.shape, ph["v"])
                if ph["stop"]:
                    vt *= np.clip(np.abs(x - d / 2) / 3.0 - 4.0 / 3.0, 0, 1)
                v[m] = vt
                s[m] = 0.03
        return v, s, ramp

    # ground speed (radar)
    tg = grid(rates["ground"])
    v_true, _, _ = profile(tg)
    vg = v_true * (1 + ar1_noise(rng, tg.size, 1 / rates["ground"], 3.0, speed_noise)) \
        + rng.normal(0, 0.02, tg.size)
    vg = np.where(v_true > 0, np.maximum(vg, 0.0), 0.0)
    # wheel (encoder): omega = v / (r (1 - s)), slip fluctuating with the soil
    tw = grid(rates["wheel"])
    v_w, s_w, _ = profile(tw)
    s_noise = ar1_noise(rng, tw.size, 1 / rates["wheel"], 1.5, slip_noise)
    s_act = np.clip(s_w + np.where(v_w > 0, s_noise, 0.0), 0.0, 0.6)
    v_fine = v_w * (1 + ar1_noise(rng, tw.size, 1 / rates["wheel"], 3.0, speed_noise))
    om = np.where(v_w > 0, v_fine / (r * (1 - s_act)), 0.0) \
        * (1 + rng.normal(0, 0.004, tw.size))
    pos = np.concatenate(([0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * np.diff(tw))))
    # drawbar force: the soil's net traction at the actual slip, draft fluctuating
    tf = grid(rates["force"])
    _, _, ramp_f = profile(tf)
    s_f = np.interp(tf, tw, s_act)
    pull = np.asarray(model.net_traction(s_f), dtype=float) * ramp_f
    fluct = 1 + ar1_noise(rng, tf.size, 1 / rates["force"], 0.6, 0.08) \
        + ar1_noise(rng, tf.size, 1 / rates["force"], slow_tau_s, slow_draft)
    f = pull * fluct + rng.normal(0, 35.0, tf.size)

    def ns(x):
        return START_NS + np.round(x * 1e9).astype(np.int64)
    changed = {k: v for k, v in p.items() if v != defaults().get(k)}
    return SoilRun(ns(tf), f, ns(tg), vg, ns(tw), om, pos, p,
                   {k: v for k, v in changed.items() if isinstance(v, float)}, slips,
                   phases, seed)
