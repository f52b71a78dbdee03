"""The pairing engine of the estimation core, ROS-free: the sorted series of each input,
the pairing rule (:func:`value_at`), the stamp checks, clock jumps, the queues of samples
waiting for a partner, and pruning (docs/node.md "Alignment"; the rule in full in
:mod:`.core`).

:class:`PairingEngine` knows signals, stamps and values only.  What a pair means is the
vehicle mode's (:mod:`.modes`), connected once at construction (:meth:`PairingEngine.connect`):

* ``paired(t, ground_speed, wheel_value, receipt_ns)``: a reference sample at stamp t
  found its partner (the values in that order whichever signal is the reference);
* ``force_settled(item, force)``: an output queued by :meth:`PairingEngine.force_at` got
  the drawbar force at its stamp (or :data:`NONE`: none within the rule);
* ``force_expired(items)``: queued outputs dropped ``horizon_s`` behind the newest stamp;
* ``cleared()``: everything waiting was dropped (a clock jump).

Its extension points (declared here, attached by :class:`~.core.EstimatorCore` on behalf
of what asks): *sample taps* (:meth:`PairingEngine.add_sample_tap`), called with each
accepted :class:`~tire_traction.signals.Sample` before it is paired, and *jump listeners*
(:meth:`PairingEngine.add_jump_listener`), called at a clock jump after the queues are
cleared.  Without taps the per-sample path is one empty-tuple test longer than none.
"""
from __future__ import annotations

import bisect
from math import isfinite
from typing import Any, Callable, List

from ..errors import SignalError
from ..signals.vocabulary import Sample, Signal
from .diagnostics import RING, InputCounters, PairingCounters

__all__ = ["Series", "value_at", "PairingEngine", "WAIT", "AFTER", "NONE", "FUTURE_NS"]

_WHEEL, _GROUND, _FORCE = Signal.WHEEL, Signal.GROUND, Signal.FORCE

#: a stamp more than this ahead of its receipt time is a future stamp [ns]
FUTURE_NS = 1_000_000_000
_RETAIN = 1_000_000_000     # partner samples kept behind the newest reference stamp [ns]
#: partner samples are pruned in batches: only once this many are older than needed (a
#: one-sample prune per message was a third of the core's time at 3 kHz: three list
#: memmoves of the whole 1-s buffer each)
_PRUNE_BATCH = 32
#: and pruning runs every this many samples (buffers and the waiting lists hold at most
#: that many more; counters of dropped samples move that much later)
_PRUNE_EVERY = 8
_MIN = -(1 << 62)


class _Sentinel:
    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return self.name


WAIT = _Sentinel("WAIT")     #: the partner has no sample at or after t yet
AFTER = _Sentinel("AFTER")   #: only samples after t, the first too far: one may come late
NONE = _Sentinel("NONE")     #: no value at t (gap too large, nearest too far)


class Series:
    """Samples of one signal kept sorted by stamp, with a 'used' flag each; ``owner.used``
    counts the samples that served an output (``owner``: anything with a ``used`` counter,
    e.g. :class:`~.diagnostics.InputCounters`), :meth:`prune` / :meth:`clear` return the
    number dropped without."""

    __slots__ = ("t", "v", "u", "inp")

    def __init__(self, owner=None):
        self.t: List[int] = []
        self.v: List[Any] = []
        self.u: List[bool] = []
        self.inp = owner

    def mark(self, i: int) -> None:
        if not self.u[i]:
            self.u[i] = True
            if self.inp is not None:
                self.inp.used += 1

    def add(self, t: int, v) -> None:
        ts = self.t
        if not ts or t > ts[-1]:
            ts.append(t)
            self.v.append(v)
            self.u.append(False)
        else:
            i = bisect.bisect_left(ts, t)
            ts.insert(i, t)
            self.v.insert(i, v)
            self.u.insert(i, False)

    def prune(self, lim: int) -> int:
        """Drop samples stamped < lim (keeping the newest); the number of unused dropped."""
        ts = self.t
        if len(ts) < 2 or ts[0] >= lim:
            return 0
        k = min(bisect.bisect_left(ts, lim), len(ts) - 1)
        unused = k - sum(self.u[:k])
        del ts[:k], self.v[:k], self.u[:k]
        return unused

    def clear(self) -> int:
        unused = len(self.t) - sum(self.u)
        self.t.clear()
        self.v.clear()
        self.u.clear()
        return unused


def value_at(series: Series, t: int, tol: int, span: int):
    """The value of ``series`` at stamp t [ns] by the pairing rule (sync tolerance ``tol``,
    interpolation span ``span`` [ns]), or :data:`WAIT` / :data:`AFTER` / :data:`NONE`; marks
    the samples it uses; returns (value, offset of the nearest sample used [ns]).  Tuple
    values are interpolated element-wise."""
    ts = series.t
    n = len(ts)
    if not n or ts[-1] < t:
        return WAIT, 0
    i = bisect.bisect_left(ts, t)
    if ts[i] == t:
        series.mark(i)
        return series.v[i], 0
    if i == 0:
        d = ts[0] - t
        if d <= tol:
            series.mark(0)
            return series.v[0], d
        return AFTER, 0
    ta, tb = ts[i - 1], ts[i]
    if tb - ta <= span:
        series.mark(i - 1)
        series.mark(i)
        va, vb = series.v[i - 1], series.v[i]
        lam = (t - ta) / (tb - ta)
        off = min(t - ta, tb - t)
        if type(va) is float:
            return va + (vb - va) * lam, off
        return tuple(a + (b - a) * lam for a, b in zip(va, vb)), off
    da, db = t - ta, tb - t
    if da <= db and da <= tol:
        series.mark(i - 1)
        return series.v[i - 1], da
    if db < da and db <= tol:
        series.mark(i)
        return series.v[i], db
    return NONE, 0


class PairingEngine:
    """Series, stamp checks, clock jumps, waiting queues and pruning of the three inputs
    (``inputs``: their :class:`~.diagnostics.InputCounters`, ``signals``: the signal of
    each, e.g. :data:`~.inputs.INPUTS` and :data:`~.inputs.INPUT_SIGNALS`).

    ``ref_is_ground``: the ground speed is the reference (``slip_reference: ground``), else
    the wheel speed.  ``clock``: steady seconds for the inputs' ``last_rx``.  The tolerances
    (``tol_ns``, ``span_ns``, ``jump_ns``, ``horizon_ns`` [ns]) are set by :meth:`configure`.
    """

    def __init__(self, inputs: List[InputCounters], signals: List[Signal], ref_is_ground: bool,
                 clock: Callable[[], float], counters: PairingCounters):
        by_sig: List[Any] = [None] * (max(signals) + 1)
        for inp, sig in zip(inputs, signals):
            by_sig[sig] = inp
        #: the input counters indexed by signal
        self.inputs = by_sig
        self._all = list(inputs)
        self.counters = counters
        self._clock = clock
        #: the series indexed by signal
        self.series = [Series(inp) if inp is not None else None for inp in by_sig]
        self._ser_w, self._ser_g, self._ser_f = (self.series[_WHEEL], self.series[_GROUND],
                                                 self.series[_FORCE])
        self.ref_is_ground = ref_is_ground
        self._ref_inp = inputs[_GROUND if ref_is_ground else _WHEEL]
        self._partner_sig = _WHEEL if ref_is_ground else _GROUND
        self._partner = self.series[self._partner_sig]
        self._pend: List[tuple] = []     # reference samples waiting: (t, value, receipt)
        self._pend_f: List[tuple] = []   # outputs waiting for a force: (t, v, power, rx, ...)
        self.newest = _MIN               # newest in-order stamp of any input [ns]
        self._held: List[Sample] = []    # samples held back by a regression
        self._since_prune = 0
        self._taps: tuple = ()
        self._jump_listeners: tuple = ()
        self._paired = self._settled = self._expired = self._cleared = None
        self.tol_ns = self.span_ns = self.jump_ns = self.horizon_ns = 0
        self._jump_s = 0.0

    # ------------------------------------------------------------------ set-up
    def connect(self, paired: Callable, force_settled: Callable, force_expired: Callable,
                cleared: Callable) -> None:
        """The vehicle mode's callbacks (see the module docstring); once, at construction."""
        if self._paired is not None:
            raise RuntimeError("the pairing engine is connected already")
        self._paired, self._settled = paired, force_settled
        self._expired, self._cleared = force_expired, cleared

    def configure(self, sync_tolerance_s: float, interpolation_span_s: float,
                  clock_jump_threshold_s: float, horizon_s: float) -> None:
        """The pairing tolerances [s] (at start and after a live change)."""
        self.tol_ns = int(round(sync_tolerance_s * 1e9))
        self.span_ns = int(round(interpolation_span_s * 1e9))
        self.jump_ns = int(round(clock_jump_threshold_s * 1e9))
        self.horizon_ns = int(round(horizon_s * 1e9))
        self._jump_s = clock_jump_threshold_s

    def add_sample_tap(self, tap: Callable[[Sample], None]) -> None:
        """Call ``tap(sample)`` with every sample accepted from now on (held samples of a
        clock jump included, when they are processed), before it is paired."""
        self._taps = self._taps + (tap,)

    def remove_sample_tap(self, tap: Callable[[Sample], None]) -> None:
        self._taps = tuple(x for x in self._taps if x != tap)

    @property
    def sample_taps(self) -> tuple:
        return self._taps

    def add_jump_listener(self, fn: Callable[[int], None]) -> None:
        """Call ``fn(receipt_ns)`` at each clock jump, after what waited was cleared and
        before the first sample of the new time line."""
        self._jump_listeners = self._jump_listeners + (fn,)

    def remove_jump_listener(self, fn: Callable[[int], None]) -> None:
        self._jump_listeners = tuple(x for x in self._jump_listeners if x != fn)

    @property
    def unpaired(self) -> dict:
        return {"reference": len(self._pend), "force": len(self._pend_f)}

    @property
    def force_wait_stamp(self):
        """The stamp [ns] of the oldest output waiting for a force, or None."""
        return self._pend_f[0][0] if self._pend_f else None

    # ------------------------------------------------------------------ intake
    def received(self, sig: Signal) -> InputCounters:
        """Count a message of input ``sig`` (before decoding); its counters."""
        inp = self.inputs[sig]
        inp.count += 1
        inp.window_count += 1
        inp.last_rx = self._clock()
        return inp

    def scalar(self, sig: Signal, decode, buf, receipt_ns: int) -> None:
        """The intake of a one-value signal (ground speed [m/s], drawbar force [N]) from its
        raw message ``buf``."""
        inp = self.inputs[sig]
        inp.count += 1
        inp.window_count += 1
        inp.last_rx = self._clock()
        try:
            t, x = decode(buf)
        except SignalError as exc:
            inp.problem(exc)
            return
        if not isfinite(x):
            inp.nonfinite()
            return
        self.intake(inp, sig, t or receipt_ns, x, receipt_ns)

    def intake(self, inp: InputCounters, sig: Signal, t: int, v, rx: int) -> None:
        """Latency, stamp checks, pairing of one decoded, finite sample.  The common case
        (a stamp newer than the last, not in the future, no jump under way) skips the
        stamp checks."""
        i = inp.lat_i                       # the latency ring
        inp.lat[i] = (rx - t) * 1e-9
        inp.lat_i = i + 1 if i + 1 < RING else 0
        if inp.lat_n < RING:
            inp.lat_n += 1
        last = inp.last_stamp
        if (last is not None and t > last and inp.regressed_at is None and not inp.ceiling
                and t <= rx + FUTURE_NS):
            inp.last_stamp = t
        elif not self._stamp(inp, sig, t, v, rx):
            return
        self.dispatch(sig, t, v, rx)

    # ------------------------------------------------------------------ stamps, jumps
    def _stamp(self, inp: InputCounters, sig: Signal, t: int, v, rx: int) -> bool:
        """Duplicate / out-of-order / future / regression checks; True: process now."""
        if inp.ceiling:                     # after clock_jump(): from the old time line?
            if t > rx + self.jump_ns:
                inp.pre_jump_dropped += 1
                return False
            inp.ceiling = False
        if inp.regressed_at is not None:
            return self._hold(inp, sig, t, v, rx)
        last = inp.last_stamp
        if last is not None:
            if t == last:
                inp.duplicates += 1
                return False
            if t < last:
                if last - t > self.jump_ns:
                    inp.regressed_at = rx
                    inp.new_last = None
                    return self._hold(inp, sig, t, v, rx)
                inp.out_of_order += 1
                return True
        if t > rx + FUTURE_NS and rx:
            inp.future += 1
            return True
        inp.last_stamp = t
        return True

    def _hold(self, inp: InputCounters, sig: Signal, t: int, v, rx: int) -> bool:
        if inp.new_last is not None and t == inp.new_last:
            inp.duplicates += 1
            return False
        inp.new_last = t if inp.new_last is None else max(inp.new_last, t)
        self._held.append(Sample(sig, t, v, rx))
        active = [i for i in self._all if i.last_rx is not None and i.count > 0
                  and i.last_stamp is not None]
        if all(i.regressed_at is not None for i in active):
            self._declare_jump(f"stamps of every input went back by more than "
                               f"{self._jump_s:g} s", rx)
        elif rx - inp.regressed_at > self.jump_ns:
            self._reset_input(inp, sig)
        return False

    def _declare_jump(self, why: str, rx: int) -> None:
        self.counters.jump(why)
        self._clear_pending(rx)
        held, self._held = self._held, []
        for inp in self._all:
            inp.last_stamp = inp.new_last
            inp.regressed_at = None
            inp.new_last = None
        self.newest = _MIN
        for s in held:
            self.dispatch(*s)

    def _reset_input(self, inp: InputCounters, sig: Signal) -> None:
        inp.stamp_resets += 1
        inp.last_stamp = inp.new_last
        inp.regressed_at = None
        inp.new_last = None
        mine = [h for h in self._held if h.signal == sig]
        self._held = [h for h in self._held if h.signal != sig]
        inp.unused += self.series[sig].clear()
        for s in mine:
            self.dispatch(*s)

    def clock_jump(self, receipt_ns: int, why: str) -> None:
        """Declare a clock jump now (see :meth:`~.core.EstimatorCore.clock_jump`)."""
        self.counters.jump(why)
        self._clear_pending(receipt_ns)
        self._held = []
        for inp in self._all:
            inp.last_stamp = None
            inp.regressed_at = None
            inp.new_last = None
            inp.ceiling = True
        self.newest = _MIN

    def _clear_pending(self, rx: int) -> None:
        self._ref_inp.unmatched += len(self._pend)
        self._pend = []
        self._pend_f = []
        ins = self.inputs
        ins[_WHEEL].unused += self._ser_w.clear()
        ins[_GROUND].unused += self._ser_g.clear()
        ins[_FORCE].unused += self._ser_f.clear()
        self._cleared()
        for fn in self._jump_listeners:
            fn(rx)

    # ------------------------------------------------------------------ pairing
    def dispatch(self, sig: Signal, t: int, v, rx: int) -> None:
        """Pair one accepted sample (after the taps have seen it)."""
        taps = self._taps
        if taps:
            s = Sample(sig, t, v, rx)
            for tap in taps:
                tap(s)
        # a sample may settle what waits for its signal up to its stamp, but never beyond the
        # newest in-order stamp of that signal (a future-stamped glitch settles nothing)
        if t > self.newest and not (rx and t > rx + FUTURE_NS):
            self.newest = t
        if sig == _FORCE:
            self._ser_f.add(t, v)
            pf = self._pend_f
            if pf:
                upto = min(t, self.inputs[_FORCE].last_stamp or t)
                if pf[0][0] <= upto:
                    self._resolve_force(upto)
                if upto < t:                   # a future stamp: settles its own stamp only
                    self._resolve_exact(pf, t, self._resolve_force)
        elif (sig == _GROUND) == self.ref_is_ground:
            self._on_reference(t, v, rx)
        else:
            ser = self._partner
            ser.add(t, v)
            pend = self._pend
            if pend:
                upto = min(t, self.inputs[sig].last_stamp or t)
                if pend[0][0] <= upto:
                    self._resolve_reference(upto)
                if upto < t:
                    self._resolve_exact(pend, t, self._resolve_reference)
        self._since_prune += 1
        if self._since_prune >= _PRUNE_EVERY:
            self._prune()

    @staticmethod
    def _resolve_exact(pend: list, t: int, resolve) -> None:
        """Resolve the waiting entries stamped exactly t (behind a future-stamped sample)."""
        i = bisect.bisect_left(pend, (t,))
        j = i
        while j < len(pend) and pend[j][0] == t:
            j += 1
        if j > i:
            head, pend[:] = pend[:i], pend[i:]
            resolve(t)
            pend[:0] = head

    def _ready(self, sig: Signal, t: int, series: Series) -> bool:
        """Whether signal ``sig`` can be evaluated at t: it has delivered an in-order sample
        stamped at or after t, or a sample stamped exactly t (a future-stamped one too)."""
        last = self.inputs[sig].last_stamp
        if last is not None and last >= t:
            return True
        ts = series.t
        i = bisect.bisect_left(ts, t)
        return i < len(ts) and ts[i] == t

    def _on_reference(self, t: int, v, rx: int) -> None:
        partner = self._partner
        val = WAIT
        if self._ready(self._partner_sig, t, partner):
            val, off = value_at(partner, t, self.tol_ns, self.span_ns)
        if val is WAIT or val is AFTER:
            pend = self._pend
            if not pend or t >= pend[-1][0]:
                pend.append((t, v, rx))
            else:
                bisect.insort(pend, (t, v, rx))
            return
        self._pair(t, v, val, off, rx)

    def _resolve_reference(self, upto: int) -> None:
        pend = self._pend
        partner = self._partner
        k = 0
        while k < len(pend) and pend[k][0] <= upto:
            t, v, rx = pend[k]
            val, off = value_at(partner, t, self.tol_ns, self.span_ns)
            self._pair(t, v, val, off, rx)
            k += 1
        del pend[:k]

    def _pair(self, t: int, ref, other, off: int, rx: int) -> None:
        """Count one reference sample with the partner value :func:`value_at` gave it, and
        hand the pair to the mode (unmatched: counted only)."""
        ref_inp = self._ref_inp
        if other is NONE or other is AFTER or other is WAIT:
            ref_inp.unmatched += 1
            return
        ref_inp.used += 1
        c = self.counters
        c.offsets[c.off_i] = off * 1e-9
        c.off_i = (c.off_i + 1) % RING
        if c.off_n < RING:
            c.off_n += 1
        if self.ref_is_ground:
            self._paired(t, ref, other, rx)
        else:
            self._paired(t, other, ref, rx)

    def force_at(self, item: tuple):
        """The drawbar force [N] at ``item``'s stamp (its first field; ``item`` is what the
        mode gets back in ``force_settled``): the value; :data:`NONE` (counted unmatched);
        or :data:`WAIT`: ``item`` is queued until the force arrives."""
        t = item[0]
        fval = WAIT
        last = self.inputs[_FORCE].last_stamp          # (_ready, its common case inlined)
        if (last is not None and last >= t) or self._ready(_FORCE, t, self._ser_f):
            fval, _ = value_at(self._ser_f, t, self.tol_ns, self.span_ns)
        if fval is WAIT or fval is AFTER:
            pf = self._pend_f
            if not pf or t >= pf[-1][0]:
                pf.append(item)
            else:
                bisect.insort(pf, item)
            return WAIT
        if fval is NONE:
            self.inputs[_FORCE].unmatched += 1
        return fval

    def _resolve_force(self, upto: int) -> None:
        """Settle the queued outputs stamped up to ``upto`` with the force at their stamp
        (the mode's ``force_settled``; unmatched ones counted)."""
        pf = self._pend_f
        settled = self._settled
        k = 0
        while k < len(pf) and pf[k][0] <= upto:
            item = pf[k]
            fval, _ = value_at(self._ser_f, item[0], self.tol_ns, self.span_ns)
            if fval is NONE or fval is WAIT or fval is AFTER:
                self.inputs[_FORCE].unmatched += 1
                fval = NONE
            settled(item, fval)
            k += 1
        del pf[:k]

    def _prune(self) -> None:
        """Drop partner samples no output can need any more (older than the newest reference
        stamp by ``_RETAIN`` + the interpolation span, and than anything waiting), counting
        the unused ones; drop waiting samples ``horizon_s`` behind the newest stamp.  Runs
        every ``_PRUNE_EVERY`` dispatched samples."""
        self._since_prune = 0
        ser_w, ser_g, ser_f = self._ser_w, self._ser_g, self._ser_f
        ins = self.inputs
        span_tol = self.span_ns + self.tol_ns
        ref = self._ref_inp.last_stamp
        if ref is not None and (len(ser_w.t) > 64 or len(ser_g.t) > 64 or len(ser_f.t) > 64):
            keep = ref - _RETAIN - span_tol
            if self._pend:
                keep = min(keep, self._pend[0][0] - span_tol)
            # (hot path: prune() only where it drops a batch, i.e. the _PRUNE_BATCH-th oldest
            # sample is prunable; most messages leave every series alone)
            tw, tg, tf = ser_w.t, ser_g.t, ser_f.t
            b = _PRUNE_BATCH
            if len(tw) > b and tw[b] < keep:
                ins[_WHEEL].unused += ser_w.prune(keep)
            if len(tg) > b and tg[b] < keep:
                ins[_GROUND].unused += ser_g.prune(keep)
            if len(tf) > b:
                kf = keep if not self._pend_f else min(keep, self._pend_f[0][0] - span_tol)
                if tf[b] < kf:
                    ins[_FORCE].unused += ser_f.prune(kf)
        lim = self.newest - self.horizon_ns - self.tol_ns
        pend = self._pend
        if pend and pend[0][0] < lim:
            k = bisect.bisect_left(pend, (lim,))
            self._ref_inp.unmatched += k
            del pend[:k]
        pf = self._pend_f
        if pf and pf[0][0] < lim:
            k = bisect.bisect_left(pf, (lim,))
            ins[_FORCE].unmatched += k
            self._expired(pf[:k])
            del pf[:k]

