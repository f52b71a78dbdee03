"""The estimation core's online soil identification and slip advice (``identify.*``,
``advice.*``; docs/identification.md §10), ROS-free.

:class:`SoilWiring` is what :class:`~tire_traction.estimator.core.EstimatorCore` keeps when
``identify.enabled`` or ``advice.enabled`` is true; with both false the core has none and its
per-message path is the one it always was (nothing here is called).  It attaches through the
extension points the core declares, and uses nothing of the core but its public API:

* identification: a *sample tap* (``EstimatorCore.add_sample_tap``) -- every sample the
  core accepts (held samples of a clock jump included) goes into the identifier's arrival
  buffer by three bound ``array.append`` calls (a fourth pair for the torque), and the
  buffer is handed to the segmenter every ``PROCESS_PERIOD_S`` of **stamp** time;
* ``identify.apply``: the *prediction selector* (``EstimatorCore.set_prediction_selector``)
  picks the prediction function by the output's stamp (the wheel model's, or the tractor's
  in tractor mode: the core's mode decides which, ``EstimatorCore.build_prediction``);
* advice: *emitter wrappers* of the slip and measured-force outputs
  (``EstimatorCore.outputs``) count the valid slips and the measured forces per
  ``advice.period_s`` of stamp time.

Every output this adds is a function of the stamped inputs only, not of how the topics
interleave or of the caller's clock, so the live node and ``tire-traction estimate`` agree:

* the estimate of a pass *takes effect* at the stamp Q = the first multiple of
  ``PROCESS_PERIOD_S`` at least ``max_gap_s + reorder_horizon_s + 1 s`` after the pass's last
  working sample: by then the segmenter has closed the pass whatever the arrival order (it
  settles samples ``reorder_horizon_s`` behind the newest stamp, and a pass ends
  ``max_gap_s`` after its last working sample).  ``~/soil_estimate`` is stamped Q, and with
  ``identify.apply`` every prediction stamped >= Q uses it (those stamped earlier the values
  before), so the switch is exact in stamps;
* ``~/optimal_slip``: one per ``advice.period_s`` of stamp time that had a valid slip,
  stamped with the period's newest slip stamp, once every force of the period is settled
  (paired or given up), from the period's mean slip and working share; the optimum and TE
  curve in effect at the period's start.

The caller's clock only ends a pass when the inputs stop (:meth:`SoilWiring.poll`: 25 s
without a message, the identifier's ``idle_flush_s``), and at the end of a run
(:meth:`SoilWiring.finish`): what is pending is then released at once, with the same stamps.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Dict, List, Optional, Tuple

from ..analysis.advice import Advice, SlipAdvisor, optimal_slip
from ..analysis.identification import OnlineIdentifier, joint_state_fields
from ..analysis.segmentation import SegmentationConfig
from ..config import AdviceSettings, IdentifySettings
from ..errors import ModelError, ParameterError, TireTractionError
from ..signals.vocabulary import Sample, Signal
from .outputs import LEVEL_STALE, LEVEL_WARN, Status

__all__ = ["SoilWiring", "build_identifier", "PROCESS_PERIOD_S", "RELEASE_MARGIN_S"]

#: the identifier's buffer goes to the segmenter every this much stamp time [s]
PROCESS_PERIOD_S = 10.0
#: slack of the release stamp beyond max_gap_s + reorder_horizon_s [s] (sensor spacing,
#: a late sensor)
RELEASE_MARGIN_S = 1.0
#: the inputs silent this long [s, caller's clock]: the open pass is closed, the closed
#: advice periods reported (the identifier's ``idle_flush_s``)
IDLE_FLUSH_S = 25.0
_FUTURE_NS = 1_000_000_000        # as the core: a stamp this far past its receipt is a glitch
_INF = 1 << 62
_WHEEL, _TORQUE = Signal.WHEEL, Signal.TORQUE


def build_identifier(core, settings: IdentifySettings, params=None) -> OnlineIdentifier:
    """A new identifier for the core's model parameters (or ``params``); raises
    CalibrationError / ParameterError / ModelError (the core's propose() calls it to
    validate a change before it is applied)."""
    p = dict(core.model_params if params is None else params)
    # the segmenter's slip: the rolling radius of the published slip (the rear's, tractor);
    # what it fits: the mode's (the tractor's drawbar pull), else its one-wheel default
    seg = SegmentationConfig(rolling_radius_m=core.slip_radius_m)
    return OnlineIdentifier(p, settings, segmentation=seg,
                            predictor=core.identification_predictor(p))


class SoilWiring:
    """The identification and advice state of one :class:`EstimatorCore` (see the module
    docstring).  ``core`` must have its model applied (or none: inactive until one is)."""

    def __init__(self, core, ident: IdentifySettings, advice: AdviceSettings):
        self.core = core
        self.ident_settings = ident
        self.advice_settings = advice
        self.ident: Optional[OnlineIdentifier] = None
        self.error = ""                       # why the identifier could not be built
        self._period = int(round(PROCESS_PERIOD_S * 1e9))
        self._nxt = [-_INF]                   # next processing boundary [ns]
        self._pending: List[tuple] = []       # (Q, estimate, predict, advice context)
        self.current = None                   # the estimate in effect
        self.current_stamp = None             # its stamp Q
        self.late_releases = 0                # released after their Q (a pass closed late)
        self.releases = 0
        self._last_rx = 0
        self._due_lo = None
        # the prediction in effect by stamp: (Q, before, from Q on) or None
        self._switch = None
        self._predict_now = None              # the predict function in effect (newest)
        # advice
        self._advisor: Optional[SlipAdvisor] = None
        self._ctx_switch = None               # (Q, before, from Q on) advice contexts
        self._ctx_now = None                  # (optimum, model, soil words)
        self._buckets: Dict[int, list] = {}
        self._kmax = -_INF
        self.last_advice: Optional[Advice] = None
        self._last_advice_clock = None
        self.advices = 0
        # idle detection (caller's clock)
        self._poll_count = -1
        self._poll_at = None
        self._idle_done = False
        self._tapped = False                  # the sample tap attached
        self._selecting = False               # the prediction selector attached
        self._wrappers: Tuple = ()            # the emitter wrappers attached: (key, fn)
        self._cfg_ctx = None
        self._applied_settings = (None, None)
        core.add_jump_listener(self.clock_jump)
        self.configure(ident, advice)

    # ------------------------------------------------------------------ configuration
    def _configured_predict(self):
        return self.core.configured_prediction()

    def _configured_context(self):
        """(optimum, model, words) of the configured parameters: the tractor's TE curve in
        tractor mode, else the wheel model's (solved once per model)."""
        m = self.core.prediction_model
        if m is None:
            return None
        cached = self._cfg_ctx
        if cached is None or cached[1] is not m:
            cached = self._cfg_ctx = (optimal_slip(m), m, "with the configured soil values")
        return cached

    def _radius(self) -> float:
        return self.core.slip_radius_m

    def _predictor(self, params):
        return self.core.identification_predictor(params)

    def build_identifier(self, settings: IdentifySettings) -> OnlineIdentifier:
        return build_identifier(self.core, settings)

    def configure(self, ident: IdentifySettings, advice: AdviceSettings) -> None:
        """(Re)apply the settings: build / drop the identifier, install / remove the hooks."""
        old_i, old_a = self._applied_settings
        self.ident_settings, self.advice_settings = ident, advice
        c = self.core
        have_model = c.model is not None
        # identification
        want = ident.enabled and have_model
        if not want:
            if self.ident is not None:
                self.ident = None
                self._pending = []
                self.current = self.current_stamp = None
            self.error = "" if have_model or not ident.enabled else "no model"
        elif self.ident is None:
            try:
                self.ident = self.build_identifier(ident)
                self.error = ""
            except (TireTractionError, ValueError) as exc:
                self.ident, self.error = None, f"{type(exc).__name__}: {exc}"
            if self.ident is not None:
                self.ident.on_refit = self._on_refit
                self._nxt[0] = -_INF
                self.current = self.ident.estimate
        elif old_i is not None and ident != old_i:
            if self.ident.configure(ident):
                self._release_now()
        # advice
        if advice.enabled and have_model:
            if self._advisor is None or advice != old_a:
                self._advisor = SlipAdvisor.from_settings(
                    advice, self.ident.segmentation.force_threshold_n
                    if self.ident is not None else 500.0)
                self._aperiod = max(1, int(round(advice.period_s * 1e9)))
                self._buckets = {}
                self._kmax = -_INF
        else:
            self._advisor = None
            self._buckets = {}
        self._applied_settings = (ident, advice)
        self._reset_effect()
        self._install()

    def _effect(self, est):
        """(predict function, advice context) for an estimate (None: the configured)."""
        predict, ctx = None, None
        if est is None:
            return self._configured_predict(), (self._configured_context()
                                                if self._advisor is not None else None)
        if est.applied:
            p = dict(self.ident.prior)
            p.update(est.values())
            try:
                predict = self._build_predict(p)
            except (ModelError, ParameterError) as exc:
                self.error = f"identified values without a model solution: {exc}"
        if predict is None:
            predict = self._configured_predict()
        if self._advisor is not None:
            if est.determined and est.optimum is not None:
                try:
                    ctx = (est.optimum, self.ident.model_for_advice(), "on this soil")
                except (ModelError, ParameterError):
                    ctx = None
            if ctx is None:
                ctx = self._configured_context()
        return predict, ctx

    def _build_predict(self, params):
        """The prediction function for ``params``: built as the core builds its model for a
        parameter change (so 'applied' predicts exactly as configuring those values would)."""
        return self.core.build_prediction(params)

    def _reset_effect(self) -> None:
        """No switch pending: what the current estimate gives applies to every stamp."""
        est = self.current if self.ident is not None else None
        predict, ctx = self._effect(est)
        self._predict_now = predict
        self._switch = None
        self._ctx_now = ctx
        self._ctx_switch = None
        self._set_predict(predict)

    def _set_predict(self, predict) -> None:
        if predict is not None:
            self.core.set_prediction(predict)

    def model_changed(self, params) -> None:
        """The core applied new model (or vehicle) parameters: a new prior, a new predictor;
        the kept passes are refitted and the result applies at once (a live change)."""
        if self.ident is None:
            self.configure(self.ident_settings, self.advice_settings)
            return
        self.ident.set_prior(params, predictor=self._predictor(params))
        self._pending = []
        self._release_now(force=True)
        self.radius_changed()

    def radius_changed(self) -> None:
        """The rolling radius in use changed: the segmenter's slip rule follows."""
        if self.ident is not None and self.ident.segmentation.rolling_radius_m != self._radius():
            self.ident.set_segmentation(SegmentationConfig(rolling_radius_m=self._radius()))
            self._release_all()

    # ------------------------------------------------------------------ extension points
    def _install(self) -> None:
        """Attach to / detach from the core's extension points as the settings say."""
        c = self.core
        want_tap = self.ident is not None
        if want_tap and not self._tapped:
            self._tap = self._make_tap()
            c.add_sample_tap(self._tap)
        elif not want_tap and self._tapped:
            c.remove_sample_tap(self._tap)
        self._tapped = want_tap
        self._selecting = want_tap and self.ident_settings.apply
        c.set_prediction_selector(self._select if self._selecting else None)
        for key, w in self._wrappers:         # (re)made: they hold the advice's buckets
            c.outputs.unwrap(key, w)
        self._wrappers = ()
        if self._advisor is not None:
            thr = self._advisor.force_threshold_n
            self._wrappers = (("slip", functools.partial(self._make_out_slip)),
                              ("measured_net_traction",
                               functools.partial(self._make_out_mnt, thr=thr)))
            for key, w in self._wrappers:
                c.outputs.wrap(key, w)

    def uninstall(self) -> None:
        """Detach from every extension point; the configured predictions again."""
        self.ident = None
        self._advisor = None
        self._install()
        self.core.remove_jump_listener(self.clock_jump)
        p = self._configured_predict()
        self._set_predict(p)

    def _make_tap(self):
        """The sample tap: each accepted sample into the identifier's arrival buffer (the
        segmenter's signal codes are the core's, :class:`Signal`)."""
        a_s, a_t, a_v = self.ident.appenders()
        nxt = self._nxt
        due = self._due
        nan = math.nan

        def tap(sample: Sample) -> None:
            sig, t, v, rx = sample
            if sig == _WHEEL:                 # (omega, power[, front omega])
                om = v[0]
                a_s(_WHEEL)
                a_t(t)
                a_v(om)
                p = v[1]
                if p == p:                   # torque = power / omega, as run_online feeds it
                    a_s(_TORQUE)
                    a_t(t)
                    a_v(p / om if om else nan)
            else:                            # GROUND, FORCE: one value
                a_s(sig)
                a_t(t)
                a_v(v)
            if t >= nxt[0]:
                due(t, rx)
        return tap

    def _select(self, t: int):
        """The prediction selector (``identify.apply``): the function of stamp t while a
        switch is pending, else None (the one in effect stays)."""
        sw = self._switch
        if sw is None:
            return None
        return sw[2] if t >= sw[0] else sw[1]

    def _make_out_slip(self, out):
        P = self._aperiod
        bk = self._buckets
        report = self._report_due

        def out_slip(t, rx, s, vr, v):
            k = t // P
            b = bk.get(k)
            if b is None:
                b = bk[k] = [0, 0.0, 0, 0, t]
            b[0] += 1
            b[1] += s
            if t > b[4]:
                b[4] = t
            if k > self._kmax or len(bk) > 1:
                report(k, rx)
            if out is not None:
                out(t, rx, s, vr, v)
        return out_slip

    def _make_out_mnt(self, out, thr: float):
        P = self._aperiod
        bk = self._buckets

        def out_mnt(t, rx, f):
            k = t // P
            b = bk.get(k)
            if b is None:
                b = bk[k] = [0, 0.0, 0, 0, t]
            b[2] += 1
            if f >= thr:
                b[3] += 1
            if out is not None:
                out(t, rx, f)
        return out_mnt

    # ------------------------------------------------------------------ identification
    def _due(self, t: int, rx: int) -> None:
        """A sample at or past the next processing boundary: process, release what is due."""
        if rx and t > rx + _FUTURE_NS:
            return                           # a future-stamped glitch moves nothing
        self._last_rx = rx
        # every output so far is stamped before the boundary this sample reached
        self._due_lo = self._nxt[0]
        try:
            self.ident.process()
        finally:
            self._due_lo = None
        pend = self._pending
        while pend and pend[0][0] <= t:
            self._release(pend.pop(0), rx)
        self._nxt[0] = (t // self._period + 1) * self._period

    def _q(self, end_ns: int) -> int:
        seg = self.ident.segmentation
        d = int(round((seg.max_gap_s + seg.reorder_horizon_s + RELEASE_MARGIN_S) * 1e9))
        P = self._period
        return -((-(end_ns + d)) // P) * P

    def _on_refit(self, est, pr) -> None:
        q = self._q(int(pr.end_ns))
        lo = self._due_lo
        if lo is not None and q < lo:
            # the pass closed after the stamps had passed its release stamp (a sensor later
            # than RELEASE_MARGIN_S): it takes effect from the boundary reached now
            self.late_releases += 1
            q = lo
        predict, ctx = self._effect(est)
        item = (q, est, predict, ctx)
        pend = self._pending
        k = len(pend)
        while k and pend[k - 1][0] > q:
            k -= 1
        pend.insert(k, item)

    def _release(self, item, rx: int) -> None:
        q, est, predict, ctx = item
        now_q = q
        self.current, self.current_stamp = est, now_q
        self.releases += 1
        if predict is not None and predict != self._predict_now:
            self._switch = (now_q, self._predict_now, predict)
            self._predict_now = predict
            if not self._selecting:
                self._set_predict(predict)
        if ctx is not None:
            self._ctx_switch = (now_q, self._ctx_now, ctx)
            self._ctx_now = ctx
        out = self.core.outputs.get("soil_estimate")
        if out is not None:
            out(now_q, rx, *joint_state_fields(est))

    def _release_all(self, rx: Optional[int] = None) -> None:
        """Process and close nothing more; release every pending estimate now (end of the
        inputs, a clock jump, a live change)."""
        rx = self._last_rx if rx is None else rx
        pend, self._pending = self._pending, []
        for item in pend:
            self._release(item, rx)

    def _release_now(self, force: bool = False) -> None:
        """A live change refitted the kept passes: the result applies at once, to every
        stamp (stamped with the newest input stamp)."""
        if self.ident is None:
            return
        self._release_all()
        est = self.ident.estimate
        if not force and est is self.current:
            return
        newest = self.core.newest_stamp
        stamp = 0 if newest is None else newest
        predict, ctx = self._effect(est)
        self._release((max(0, stamp), est, predict, ctx), self._last_rx)
        self._switch = self._ctx_switch = None
        self._set_predict(self._predict_now)

    def _flush(self, rx: Optional[int]) -> None:
        if self.ident is not None:
            self.ident.flush()
            self._release_all(rx)
        self._advice_final(rx)

    def clock_jump(self, rx: int) -> None:
        """Before the first sample of a new time line: close the old line's open pass,
        release everything, and let the newest estimate apply to the new line's stamps."""
        if self.ident is not None:
            self.ident.on_clock_jump()
            self._release_all(rx)
            self._nxt[0] = -_INF
        self._switch = self._ctx_switch = None
        if self._predict_now is not None:
            self._set_predict(self._predict_now)
        if self._advisor is not None:
            self._advisor.reset()
            self._buckets.clear()
            self._kmax = -_INF

    def poll(self, now: float, rx: Optional[int] = None) -> None:
        """Each diagnostics period (caller's clock [s]): when no input message came for the
        identifier's ``idle_flush_s`` (the end of a bag, the sensors off), close the open
        pass and release what is pending."""
        if rx is not None:
            self._last_rx = rx
        n = self.core.received
        if n != self._poll_count or self._poll_at is None or now < self._poll_at:
            self._poll_count, self._poll_at, self._idle_done = n, now, False
            return
        idle = self.ident.idle_flush_s if self.ident is not None else IDLE_FLUSH_S
        if not self._idle_done and now - self._poll_at >= idle:
            self._idle_done = True
            self._flush(rx)

    def finish(self, rx: Optional[int] = None) -> None:
        """The end of a run (offline) or of the node: close the open pass, release all."""
        self._flush(rx)

    # ------------------------------------------------------------------ advice
    def _report_due(self, k_new: int, rx: int, final: bool = False) -> None:
        """Report every period before ``k_new`` (the newest with a slip) whose forces are
        all settled; ``final``: the inputs ended, no force is still to come."""
        if k_new > self._kmax:
            self._kmax = k_new
        bk = self._buckets
        P = self._aperiod
        wait = self.core.force_wait_stamp
        for k in sorted(bk):
            if k >= self._kmax:
                break
            if not final and wait is not None and wait < (k + 1) * P:
                break                         # a force of period k is still to come
            self._advise(k, bk.pop(k), rx)

    def _advice_final(self, rx: Optional[int]) -> None:
        """The end of the inputs: the closed periods are reported (the newest, still open,
        is not: the live node never sees it closed either)."""
        if self._advisor is not None and self._buckets:
            self._report_due(self._kmax, self._last_rx if rx is None else rx, final=True)

    def _advise(self, k: int, b: list, rx: int) -> None:
        ns, ss, nf, nw, tmax = b
        if ns == 0:
            return
        P = self._aperiod
        sw = self._ctx_switch
        ctx = self._ctx_now if sw is None or k * P >= sw[0] else sw[1]
        if ctx is None:
            return
        optimum, model, soil = ctx
        adv = self._advisor.fold((k + 1) * P * 1e-9, ns, ss, nf, nw, optimum, model, soil)
        self.last_advice = adv
        self._last_advice_clock = self.core.clock()
        self.advices += 1
        x, y, z = adv.vector
        out = self.core.outputs.get("optimal_slip")
        if out is not None and x == x:
            out(tmax, rx, x, y, z)

    # ------------------------------------------------------------------ diagnostics
    def statuses(self, now: float) -> List[Status]:
        out: List[Status] = []
        if self.ident_settings.enabled:
            est = self.current
            if self.ident is None or est is None:
                out.append(Status("soil identification", LEVEL_WARN,
                                  f"not running: {self.error or 'no model'}", []))
            else:
                level, msg, vals = est.diagnostic()
                vals = list(vals) + [
                    ("in_effect_from_stamp", "" if self.current_stamp is None
                     else f"{self.current_stamp * 1e-9:.3f}"),
                    ("pending", str(len(self._pending))),
                    ("releases", str(self.releases)),
                    ("late_releases", str(self.late_releases)),
                    ("last_problem", self.error)]
                out.append(Status("soil identification", level, msg, vals))
        if self.advice_settings.enabled:
            adv = self.last_advice
            stale = max(3.0 * self.advice_settings.period_s,
                        self.core.settings.stale_timeout_s)
            if self._advisor is None:
                out.append(Status("slip advice", LEVEL_WARN, "not running: no model", []))
            elif adv is None:
                out.append(Status("slip advice", LEVEL_STALE,
                                  "no slip advice yet (no valid slip)", []))
            elif now - self._last_advice_clock > stale:
                out.append(Status("slip advice", LEVEL_STALE,
                                  f"no slip advice for {now - self._last_advice_clock:.1f} s "
                                  f"(no valid slip); last: {adv.message}",
                                  list(adv.values)))
            else:
                out.append(Status("slip advice", adv.level, adv.message,
                                  list(adv.values) + [("advices", str(self.advices))]))
        return out

    def summary(self) -> Tuple[Any, Optional[int]]:
        """(the estimate in effect, its stamp)."""
        return self.current, self.current_stamp

