"""The estimation core's diagnostics, ROS-free: the counters of each input and of the
pairing, and the /diagnostics statuses built from them (levels and :class:`Status` of
:mod:`.outputs`, the one encoding the node and ``tire-traction estimate`` share).

The counters are plain slotted objects the per-message path increments directly
(:mod:`.pairing`, the vehicle modes); the statuses are built once per diagnostics period
and reset the per-period counters (``window_count``, ``nonfinite_since``, ``problem_since``).
"""
from __future__ import annotations

import math
from array import array
from typing import Dict, List, Optional, Sequence

from ..analysis.slip import SlipStatus
from .outputs import LEVEL_ERROR, LEVEL_OK, LEVEL_STALE, LEVEL_WARN, Status

__all__ = ["InputCounters", "PairingCounters", "RING", "ring_median", "input_statuses",
           "slip_status", "model_status", "LEVEL_OK", "LEVEL_WARN", "LEVEL_ERROR",
           "LEVEL_STALE", "Status"]

#: the latency and stamp-offset medians are over this many newest samples
RING = 256


def ring_median(values: array, n: int) -> float:
    """The median of the first ``n`` values of a ring (NaN when empty)."""
    if not n:
        return math.nan
    v = sorted(values[:n])
    return 0.5 * (v[(n - 1) // 2] + v[n // 2])


class InputCounters:
    """Counters of one input (all reported in /diagnostics): ``count``, ``used``,
    ``unused``, ``unmatched``, ``dropped_nonfinite``, ``decode_errors``, ``last_problem``,
    ``duplicates``, ``out_of_order``, ``future``, ``stamp_resets``, ``pre_jump_dropped``,
    ``incompatible_qos`` ({policy: count}), :meth:`latency_median` [s]; and the stamp state
    of the pairing (``last_stamp``, ``regressed_at``, ``new_last``, ``ceiling``)."""

    __slots__ = ("name", "topic", "count", "window_count", "window_start", "last_rx",
                 "last_stamp", "decode_errors", "last_problem", "dropped_nonfinite",
                 "nonfinite_since", "duplicates", "out_of_order", "future", "used", "unused",
                 "unmatched", "lat", "lat_i", "lat_n", "incompatible_qos", "regressed_at",
                 "new_last", "stamp_resets", "pre_jump_dropped", "ceiling", "problem_since")

    def __init__(self, name: str, topic: str, steady: float):
        self.name = name
        self.topic = topic
        self.count = 0
        self.window_count = 0
        self.window_start = steady
        self.last_rx = None
        self.last_stamp = None
        self.decode_errors = 0
        self.last_problem = ""
        self.problem_since = 0
        self.dropped_nonfinite = 0
        self.nonfinite_since = 0
        self.duplicates = 0
        self.out_of_order = 0
        self.future = 0
        self.used = 0
        self.unused = 0
        self.unmatched = 0
        self.lat = array("d", bytes(8 * RING))     # receipt - stamp [s], a ring
        self.lat_i = 0
        self.lat_n = 0
        self.incompatible_qos: Dict[str, int] = {}
        self.regressed_at = None        # receipt time [ns] of the first regressed sample
        self.new_last = None            # newest stamp of the held (regressed) samples
        self.stamp_resets = 0
        self.pre_jump_dropped = 0
        self.ceiling = False            # after clock_jump(): stamps far ahead are pre-jump

    def latency_median(self) -> float:
        """The median of receipt - stamp over the newest :data:`RING` samples [s]."""
        return ring_median(self.lat, self.lat_n)

    def problem(self, exc: Exception) -> None:
        """A message without a usable value (decode error)."""
        self.decode_errors += 1
        self.problem_since += 1
        self.last_problem = str(exc)

    def nonfinite(self) -> None:
        """A decoded sample with a non-finite value (dropped)."""
        self.dropped_nonfinite += 1
        self.nonfinite_since += 1

    def count_incompatible_qos(self, policy: str) -> None:
        q = self.incompatible_qos
        q[policy] = q.get(policy, 0) + 1


class PairingCounters:
    """The counters of the slip outputs: ``pairs`` (reference samples paired),
    ``status_counts`` ({SlipStatus name: n}), ``slip_min`` / ``slip_max`` (of the published,
    smoothed slip), ``clock_jumps`` and ``last_jump`` (why), and the ring of stamp offsets
    of the paired samples [s]."""

    __slots__ = ("pairs", "status_counts", "slip_min", "slip_max", "clock_jumps",
                 "last_jump", "jump_reported", "offsets", "off_i", "off_n")

    def __init__(self):
        self.pairs = 0
        self.status_counts = {st.name: 0 for st in SlipStatus}
        self.slip_min = math.inf
        self.slip_max = -math.inf
        self.clock_jumps = 0
        self.last_jump = ""
        self.jump_reported = 0
        self.offsets = array("d", bytes(8 * RING))
        self.off_i = self.off_n = 0

    def jump(self, why: str) -> None:
        self.clock_jumps += 1
        self.last_jump = why

    def offset_median(self) -> float:
        return ring_median(self.offsets, self.off_n)


def _qos_text(q: Dict[str, int]) -> str:
    return ", ".join(f"{k} ({n}×)" for k, n in q.items())


def input_statuses(inputs: Sequence[InputCounters], now: float, tol_s: float,
                   stale_s: float) -> List[Status]:
    """One ``input NAME`` status per input at steady time ``now`` [s] (sync tolerance
    ``tol_s``, stale after ``stale_s`` [s]); resets the per-period counters."""
    out: List[Status] = []
    lats = [i.latency_median() for i in inputs]
    fin = [x for x in lats if math.isfinite(x)]
    base = min(fin) if fin else math.nan
    for inp, lat in zip(inputs, lats):
        dt = max(1e-9, now - inp.window_start)
        rate = inp.window_count / dt
        age = None if inp.last_rx is None else now - inp.last_rx
        skew = lat - base if math.isfinite(lat) else math.nan
        level, msg = LEVEL_OK, "ok"
        if age is None:
            level, msg = LEVEL_STALE, "no message received yet"
            if inp.incompatible_qos:
                level, msg = LEVEL_ERROR, (f"no message: a publisher's QoS is "
                                           f"incompatible ({_qos_text(inp.incompatible_qos)})")
        elif age > stale_s:
            level, msg = LEVEL_STALE, f"stale: no message for {age:.2f} s"
        elif inp.problem_since:
            level, msg = LEVEL_WARN, (f"{inp.problem_since} message(s) without a usable "
                                      f"value since the last report: {inp.last_problem}")
            if inp.problem_since >= inp.window_count:
                level = LEVEL_ERROR
        elif inp.nonfinite_since:
            level, msg = LEVEL_WARN, (f"{inp.nonfinite_since} non-finite sample(s) "
                                      "dropped since the last report")
        elif math.isfinite(skew) and skew > tol_s:
            level, msg = LEVEL_WARN, (f"stamps {skew * 1e3:.0f} ms later than the other "
                                      f"inputs' (receipt - stamp): more than the sync "
                                      f"tolerance {tol_s * 1e3:g} ms; check its clock")
        elif inp.incompatible_qos:
            level, msg = LEVEL_WARN, ("a publisher with incompatible QoS: "
                                      f"{_qos_text(inp.incompatible_qos)}")
        vals = [("topic", inp.topic), ("rate_hz", f"{rate:.2f}"),
                ("age_s", "inf" if age is None else f"{age:.3f}"),
                ("received", inp.count), ("used", inp.used), ("unused", inp.unused),
                ("unmatched", inp.unmatched),
                ("dropped_nonfinite", inp.dropped_nonfinite),
                ("duplicates", inp.duplicates), ("out_of_order", inp.out_of_order),
                ("future_stamps", inp.future), ("decode_errors", inp.decode_errors),
                ("last_problem", inp.last_problem),
                ("latency_median_s", f"{lat:.4f}" if math.isfinite(lat) else "nan"),
                ("stamp_resets", inp.stamp_resets),
                ("pre_jump_dropped", inp.pre_jump_dropped),
                ("incompatible_qos", sum(inp.incompatible_qos.values())),
                ("incompatible_qos_policy", ",".join(inp.incompatible_qos))]
        out.append(Status(f"input {inp.name}", level, msg, vals))
        inp.window_count = 0
        inp.window_start = now
        inp.nonfinite_since = 0
        inp.problem_since = 0
    return out


def slip_status(c: PairingCounters, unpaired: Dict[str, int], reference: str,
                smoothing_window: int, tol_s: float) -> Status:
    """The ``slip`` status: WARN once after a clock jump, or when the median stamp offset of
    the paired samples exceeds the sync tolerance ``tol_s`` [s]."""
    have = c.slip_min <= c.slip_max
    n = c.off_n
    off_med = c.offset_median()
    level, msg = LEVEL_OK, "ok" if have else "no valid slip yet"
    if c.clock_jumps > c.jump_reported:
        level, msg = LEVEL_WARN, (f"clock jump ({c.last_jump}): pairing restarted, "
                                  "nothing paired across it")
        c.jump_reported = c.clock_jumps
    elif math.isfinite(off_med) and off_med > tol_s:
        level, msg = LEVEL_WARN, (f"median stamp offset of paired samples "
                                  f"{off_med * 1e3:.0f} ms > sync tolerance")
    return Status("slip", level, msg, [
        ("min", f"{c.slip_min:.6f}" if have else "nan"),
        ("max", f"{c.slip_max:.6f}" if have else "nan"),
        ("pairs", c.pairs), *[(f"status_{k.lower()}", v) for k, v in c.status_counts.items()],
        ("unpaired_reference", unpaired["reference"]),
        ("unpaired_force", unpaired["force"]),
        ("reference", reference),
        ("stamp_offset_median_s", f"{off_med:.4f}" if n else "nan"),
        ("clock_jumps", c.clock_jumps), ("last_clock_jump", c.last_jump),
        ("smoothing_window", smoothing_window)])


def model_status(model, model_params: Dict, generation: int, solve_ms: float, error: str,
                 rejected: int, last_rejection: str) -> Status:
    """The ``model`` status: OK with the solved contact, or ERROR without a model."""
    if model is None:
        return Status("model", LEVEL_ERROR, f"no model: {error}",
                      [("rejected_changes", rejected), ("last_rejection", last_rejection)])
    c: Optional[object] = getattr(model, "contact", None)
    vals = [("generation", generation), ("solve_ms", f"{solve_ms:.2f}"),
            ("kind", model_params.get("model.kind", "")),
            ("model", getattr(model, "name", "")),
            ("deformation", model_params.get("model.deformation", "")),
            ("rejected_changes", rejected), ("last_rejection", last_rejection)]
    if c is not None:
        for k in ("contact_length", "contact_width", "area", "deflection", "sinkage"):
            vals.append((k, f"{float(getattr(c, k)):.6g}"))
    return Status("model", LEVEL_OK, "solved", vals)
