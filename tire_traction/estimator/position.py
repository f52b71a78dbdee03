"""The estimation core's GNSS position (``position_topic``: sensor_msgs/NavSatFix), ROS-free.

Each estimate (each OK ``~/slip`` output, at the reference stamp t) gets the position of
the GNSS antenna at t by the core's pairing rule (docs/node.md, "Alignment"), with its own
interpolation span (``position_interpolation_span_s``, 1 s: GNSS gives 1-10 fixes a
second, where the other sensors' 0.1 s span would leave a 5 Hz receiver unpaired):

1. a fix stamped exactly t: its position;
2. else, with fixes a < t < b at most ``position_interpolation_span_s`` apart: latitude,
   longitude, altitude and the nine covariance entries linearly interpolated;
3. else the nearer of a and b when within ``sync_tolerance_s``;
4. else no position for that estimate (counted ``unmatched``).

An estimate waits until a fix stamped at or after t has arrived (at most ``horizon_s``,
5 s of estimate stamps; then it is dropped, counted), so ``~/position`` is a function of
the stamps and values only: the node and ``tire-traction estimate`` give the same messages.
``~/position`` is a NavSatFix stamped t; its status, service and covariance type are those
of the fix nearest to t, its covariance the interpolated one (ENU [m^2]).

Fixes with ``status.status < 0`` (no fix) are counted (``no_fix``) and ignored, as are
non-finite ones (``dropped_nonfinite``); a stamp equal to the newest is a duplicate; a stamp
more than ``clock_jump_threshold_s`` older than the newest restarts the position time line
(``stamp_resets``: the fixes kept and the estimates waiting are dropped).  A clock jump of
the core clears what waits, as it clears the other inputs.

The core attaches this only when ``position_topic`` is set (the node: default ``fix``;
``tire-traction estimate``: when the bag has that topic): it wraps the core's slip emitter
(``EstimatorCore.outputs``) and listens to its clock jumps, both extension points of the
core, so without a position input the per-message path is the one it always was.  The
``input position`` diagnostic status appears once a fix message has been received (or a
publisher's QoS was incompatible).
"""
from __future__ import annotations

import bisect
import math
from typing import List, Optional

from ..errors import SignalError
from ..signals import NAV_SAT_FIX, Signal, make_decoder
from .outputs import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, Status
from .pairing import AFTER, NONE, WAIT, Series, value_at

__all__ = ["PositionWiring"]

_RETAIN = 1_000_000_000      # fixes kept behind what an estimate can still need [ns]


class PositionWiring:
    """The position pairing of one :class:`~tire_traction.estimator.core.EstimatorCore`.

    Counters: ``received``, ``used`` (fixes that served a position), ``no_fix``,
    ``dropped_nonfinite``, ``decode_errors``, ``duplicates``, ``out_of_order``,
    ``stamp_resets``, ``positioned`` (estimates given a position), ``unmatched`` (estimates
    without one), ``last_problem``.
    """

    def __init__(self, core, topic: str = "fix", span_s: float = 1.0):
        # the core's own pairing rule; its engine's tolerances read per use (they are live)
        self._eng = core.engine
        self.topic = topic
        self._dec = make_decoder(Signal.POSITION, NAV_SAT_FIX)
        self._series = Series(self)     # counts self.used (the fixes that served)
        self._meta = {}                # stamp -> (status, service, covariance type)
        self._pend: List[tuple] = []   # estimates waiting: (t, rx)
        self._last: Optional[int] = None   # newest in-order fix stamp
        self._newest_est: Optional[int] = None
        self._span = int(round(span_s * 1e9))
        self.received = self.used = self.no_fix = self.dropped_nonfinite = 0
        self.decode_errors = self.duplicates = self.out_of_order = self.stamp_resets = 0
        self.positioned = self.unmatched = 0
        self.last_problem = ""
        self.incompatible_qos = {}     # policy -> events (the node's subscription)
        self._no_fix_reported = 0
        self.last_rx = None
        self.last_fix = None           # the newest usable Fix
        #: the first and the newest position given to an estimate: (stamp [ns], status,
        #: latitude [deg], longitude [deg], altitude [m]), or None
        self.first_position = self.last_position = None
        self._emit = core.outputs.get("position")
        self._core = core
        self._wrapped = core.outputs.get("slip") is not None and self._emit is not None
        if self._wrapped:
            core.outputs.wrap("slip", self._wrap_slip)
        core.add_jump_listener(self._jumped)

    def _wrap_slip(self, inner):
        """The slip emitter's wrapper: each estimate asks for its position."""
        if inner is None:
            return None

        def slip(t, rx, *values):
            inner(t, rx, *values)
            self._estimate(t, rx)
        return slip

    def _jumped(self, receipt_ns: int) -> None:
        self.clear()

    # ------------------------------------------------------------------ intake
    def fix(self, buf, receipt_ns: int) -> None:
        """A NavSatFix message (raw CDR) received at ``receipt_ns``."""
        self.received += 1
        self.last_rx = receipt_ns
        try:
            f = self._dec(buf)
        except SignalError as exc:
            self.decode_errors += 1
            self.last_problem = str(exc)
            return
        if f.status < 0:
            self.no_fix += 1
            return
        vals = (f.latitude, f.longitude, f.altitude) + tuple(f.covariance)
        if not all(map(math.isfinite, vals[:3])):
            self.dropped_nonfinite += 1
            return
        t = f.stamp_ns or receipt_ns
        last = self._last
        if last is not None:
            if t == last:
                self.duplicates += 1
                return
            if t < last:
                if last - t > self._eng.jump_ns:
                    self.stamp_resets += 1
                    self.clear()
                    last = None
                else:
                    self.out_of_order += 1
        self._series.add(t, vals)
        self._meta[t] = (f.status, f.covariance_type)
        self.last_fix = f
        if last is None or t > last:
            self._last = t
            pend = self._pend
            if pend and pend[0][0] <= t:
                self._resolve(t)
        self._prune()

    def _estimate(self, t: int, rx: int) -> None:
        if self._newest_est is not None and t < self._newest_est - self._eng.jump_ns:
            self.clear()                          # the estimates' time line went back
        if self._newest_est is None or t > self._newest_est:
            self._newest_est = t
        pend = self._pend
        if self._last is not None and self._last >= t and not pend:
            self._settle(t, rx)
        else:
            if not pend or t >= pend[-1][0]:
                pend.append((t, rx))
            else:
                bisect.insort(pend, (t, rx))
            lim = self._newest_est - self._eng.horizon_ns
            if pend[0][0] < lim:
                k = bisect.bisect_left(pend, (lim,))
                self.unmatched += k
                del pend[:k]

    def _resolve(self, upto: int) -> None:
        pend = self._pend
        k = 0
        while k < len(pend) and pend[k][0] <= upto:
            self._settle(*pend[k])
            k += 1
        del pend[:k]

    def _settle(self, t: int, rx: int) -> None:
        ser = self._series
        v, _off = value_at(ser, t, self._eng.tol_ns, self._span)
        if v is WAIT or v is AFTER or v is NONE:
            self.unmatched += 1
            return
        ts = ser.t
        i = bisect.bisect_left(ts, t)
        if i >= len(ts) or (i > 0 and t - ts[i - 1] <= ts[i] - t):
            i -= 1
        status, ctype = self._meta[ts[i]]
        self.positioned += 1
        self.last_position = (t, status, v[0], v[1], v[2])
        if self.first_position is None:
            self.first_position = self.last_position
        self._emit(t, rx, status, v[0], v[1], v[2], v[3:12], ctype)

    def summary(self) -> dict:
        """The counters and the first / last position (``estimate --json``'s ``position``)."""
        def fix(p):
            return None if p is None else {"stamp_ns": p[0], "status": p[1],
                                           "latitude_deg": p[2], "longitude_deg": p[3],
                                           "altitude_m": p[4]}
        return {"topic": self.topic, "received": self.received, "no_fix": self.no_fix,
                "dropped_nonfinite": self.dropped_nonfinite,
                "decode_errors": self.decode_errors, "positioned": self.positioned,
                "unmatched": self.unmatched, "first": fix(self.first_position),
                "last": fix(self.last_position)}

    def _prune(self) -> None:
        ts = self._series.t
        if len(ts) < 64:
            return
        keep = (self._newest_est if self._newest_est is not None else ts[-1]) - _RETAIN
        if self._pend:
            keep = min(keep, self._pend[0][0])
        keep -= self._span + self._eng.tol_ns
        if ts[32] < keep:
            k = min(bisect.bisect_left(ts, keep), len(ts) - 1)
            for s in ts[:k]:
                self._meta.pop(s, None)
            self._series.prune(keep)

    def clear(self) -> None:
        """Drop the fixes kept and the estimates waiting (a clock jump, a stamp reset)."""
        self.unmatched += len(self._pend)
        self._pend = []
        self._series.clear()
        self._meta.clear()
        self._last = None
        self._newest_est = None

    def uninstall(self) -> None:
        """Detach from the core: its slip emitter unwrapped, no clock-jump listener."""
        if self._wrapped:
            self._core.outputs.unwrap("slip", self._wrap_slip)
            self._wrapped = False
        self._core.remove_jump_listener(self._jumped)

    # ------------------------------------------------------------------ diagnostics
    def statuses(self) -> List[Status]:
        """``input position`` once a fix message has arrived (none before): WARN when
        messages without fix came since the last report, or no usable fix at all."""
        q = self.incompatible_qos
        if not self.received:
            if not q:
                return []
            pol = ", ".join(f"{k} ({n}×)" for k, n in q.items())
            return [Status("input position", LEVEL_ERROR, "no message: a publisher's QoS is "
                           f"incompatible ({pol})", [("topic", self.topic),
                                                     ("incompatible_qos", sum(q.values()))])]
        level, msg = LEVEL_OK, "ok"
        good = self.received - self.no_fix - self.decode_errors - self.dropped_nonfinite
        fresh = self.no_fix - self._no_fix_reported
        self._no_fix_reported = self.no_fix
        if good <= 0:
            level, msg = LEVEL_WARN, (f"no usable fix yet: {self.no_fix} without fix "
                                      f"(status < 0), {self.decode_errors} undecodable")
        elif fresh:
            level, msg = LEVEL_WARN, (f"{fresh} message(s) without fix (status < 0) ignored "
                                      "since the last report")
        f = self.last_fix
        vals = [("topic", self.topic), ("received", self.received), ("used", self.used),
                ("no_fix", self.no_fix), ("dropped_nonfinite", self.dropped_nonfinite),
                ("decode_errors", self.decode_errors), ("duplicates", self.duplicates),
                ("out_of_order", self.out_of_order), ("stamp_resets", self.stamp_resets),
                ("positioned", self.positioned), ("unmatched", self.unmatched),
                ("last_status", f.status if f is not None else ""),
                ("last_problem", self.last_problem),
                ("incompatible_qos", sum(q.values()))]
        return [Status("input position", level, msg, vals)]
