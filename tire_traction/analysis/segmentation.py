"""A field run → passes → n_i window means → one experimental point per pass.

The paper's table 2 gives, per operating point, the mean of nine measurements of net traction
with its standard error and 95 % confidence interval. This module turns a recorded run into
such points.

Rule (all thresholds in :class:`SegmentationConfig`):

1. **Samples.** Each signal is a series of (header stamp [ns], value). Non-finite values are
   dropped and counted; each series is sorted by stamp; repeated stamps keep the first sample.
2. **Working samples.** A force sample is *working* when the drawbar force ≥
   ``force_threshold_n`` (plough in the ground) and the ground speed at its stamp is ≥
   ``min_speed_m_s`` (tractor moving; unknown speed does not veto).
3. **Passes.** Consecutive working samples closer than ``max_gap_s`` in time belong to the
   same pass; a longer gap (headland turn with the plough lifted, a stop, a sensor dropout
   longer than ``max_gap_s``) ends it. Stretches shorter than ``min_pass_s`` are not passes.
4. **Trim.** ``trim_s`` seconds (or, if ``trim_fraction`` > 0, that fraction of the pass
   duration) are cut at both ends of a pass (plough lowering / lifting transients). All finite
   force samples with stamps inside the trimmed span are the pass samples.
5. **Windows.** The pass samples are split into ``windows`` (n_i, default 9) consecutive
   groups of equal sample count (``numpy.array_split``: sizes differ by at most one). Each
   window gives one measurement: its mean force [N], its mean slip [-] and, when torque is
   recorded, its mean traction efficiency [-].
6. **Point.** mean = mean of the n_i window means; SE = std(ddof=1)/√n_i;
   CI half-width = t(0.975, n_i − 1)·SE. The point's slip is the mean of the window slips.
   A pass with fewer samples than n_i (or no valid slip) is skipped with a warning; when all
   passes are unusable :class:`SegmentationError` is raised.

Slip per force sample: the wheel angular speed ω and ground speed v are linearly interpolated
at the force stamp between their bracketing samples; the value is used only when the nearest
sample of each series is within ``align_tolerance_s``. Slip is then
``tire_traction.analysis.slip.slip_ratio(ω, v, r_rolling)``; samples whose status is not OK
(standstill, skid, reversing, invalid) have no slip and are left out of the slip means (their
force still counts). Measured traction efficiency per sample is F·v / (T·ω) where the axle
torque T is recorded and T·ω > 0. A wheel / ground / torque sample is not interpolated across
a gap of more than ``max_interp_gap_s`` (60 s) in its series: a force sample within the tolerance of
the last sample before such a dropout has no value from that series (it bounds the memory of
the streaming segmenter when a sensor dies; with gaps up to 60 s nothing changes).

Streaming
---------
:class:`StreamingSegmenter` applies exactly this rule to samples arriving in storage order
(a bag read front to back), with memory bounded by the longest pass, not by the run: it keeps
a reorder buffer of ``reorder_horizon_s`` (10 s) of stamps, settles (sorts, de-duplicates)
what is older than the newest stamp seen minus the horizon, aligns each force sample with
ω, v and T as soon as its bracketing samples are settled, feeds the pass detector, and when a
pass closes (no working sample for ``max_gap_s``) computes its :class:`PassResult` and drops
its samples. Stamps may be out of order across and within topics by up to the horizon; a
sample whose stamp is more than the horizon older than the newest stamp seen before it (any
signal) is *late*: it is dropped, counted and reported in a warning (the batch rule would
have sorted it in). :func:`segment_run` (arrays in memory) is the same code path, fed in
stamp order, so it never has late samples.
"""

import math
from array import array
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np
from scipy import stats

from ..config.node import DEFAULT_ROLLING_RADIUS_M
from ..errors import AnalysisError, SegmentationError
from ..signals.vocabulary import Signal
from . import slip as _slip

__all__ = ['SegmentationConfig', 'SegmentationError', 'PassResult', 'SegmentationResult',
           'Series', 'clean_series', 'detect_passes', 'trimmed_indices', 'window_slices',
           'point_statistics', 'interpolate_at', 'slip_series', 'check_rolling_radius',
           'segment_run',
           'StreamingSegmenter', 'FORCE', 'GROUND', 'WHEEL', 'TORQUE']

#: signal codes of :class:`StreamingSegmenter`: the package's one signal vocabulary
#: (:class:`tire_traction.signals.Signal`)
FORCE, GROUND, WHEEL, TORQUE = Signal.FORCE, Signal.GROUND, Signal.WHEEL, Signal.TORQUE
_SIGNAL_NAMES = ('force', 'ground speed', 'wheel speed', 'torque')
_FAR = 1 << 62                      # beyond any stamp [ns]


@dataclass
class SegmentationConfig:
    """Options of the segmentation rule (see the module docstring)."""

    windows: int = 9                  #: n_i, measurements per pass
    trim_s: float = 5.0               #: [s] cut at each end of a pass
    trim_fraction: float = 0.0        #: [-] if > 0, cut this fraction of the pass at each end
    force_threshold_n: float = 500.0  #: [N] plough working at or above this drawbar force
    min_speed_m_s: float = 0.2        #: [m/s] tractor moving at or above this ground speed
    max_gap_s: float = 2.0            #: [s] longer gaps in working samples end a pass
    min_pass_s: float = 10.0          #: [s] shorter working stretches are not passes
    align_tolerance_s: float = 0.25   #: [s] wheel/ground sample must be this close to a force stamp
    rolling_radius_m: float = DEFAULT_ROLLING_RADIUS_M    #: [m] r_rolling in s = 1 − v/(ω r)
    max_interp_gap_s: float = 60.0    #: [s] no interpolation across longer gaps (math.inf: none)
    reorder_horizon_s: float = 10.0   #: [s] streaming: stamps may be this much out of order

    def validate(self):
        if int(self.windows) != self.windows or self.windows < 2:
            raise AnalysisError(f'windows must be an integer >= 2, got {self.windows}')
        if not (self.trim_s >= 0):
            raise AnalysisError(f'trim_s must be >= 0 s, got {self.trim_s}')
        if not (0 <= self.trim_fraction < 0.5):
            raise AnalysisError(f'trim_fraction must be in [0, 0.5), got {self.trim_fraction}')
        check_rolling_radius(self.rolling_radius_m)
        for name in ('max_gap_s', 'min_pass_s', 'align_tolerance_s', 'max_interp_gap_s'):
            if not (getattr(self, name) > 0):
                raise AnalysisError(f'{name} must be > 0, got {getattr(self, name)}')
        if not (0 <= self.reorder_horizon_s < 1e6):
            raise AnalysisError(f'reorder_horizon_s must be in [0, 1e6) s, got '
                             f'{self.reorder_horizon_s}')
        return self

    def _max_span_ns(self) -> Optional[int]:
        g = self.max_interp_gap_s
        return int(g * 1e9) if math.isfinite(g) else None


@dataclass
class Series:
    """A sorted, finite time series: stamps [ns] (int64) and values (float64)."""

    t: np.ndarray
    v: np.ndarray
    dropped: int = 0      #: non-finite values removed
    duplicates: int = 0   #: repeated stamps removed


def clean_series(t, v) -> Series:
    """Drop non-finite values, sort by stamp, drop repeated stamps (keeps the first)."""
    t = np.asarray(t, dtype=np.int64).ravel()
    v = np.asarray(v, dtype=float).ravel()
    if t.shape != v.shape:
        raise SegmentationError(f'stamps and values differ in length: {t.size} vs {v.size}')
    ok = np.isfinite(v)
    dropped = int(t.size - np.count_nonzero(ok))
    t, v = t[ok], v[ok]
    order = np.argsort(t, kind='stable')
    t, v = t[order], v[order]
    keep = np.ones(t.size, dtype=bool)
    if t.size > 1:
        keep[1:] = t[1:] != t[:-1]
    dups = int(t.size - np.count_nonzero(keep))
    return Series(t[keep], v[keep], dropped, dups)


def interpolate_at(series: Series, t_query, tolerance_ns: int,
                   max_span_ns: Optional[int] = None) -> np.ndarray:
    """Linear interpolation of ``series`` at ``t_query`` [ns]; NaN where no sample is within
    ``tolerance_ns`` of the query stamp, or outside the series' span, or (with
    ``max_span_ns``) where the bracketing samples are more than ``max_span_ns`` apart.

    Only the bracketing samples of each query matter (offsets are exact integers in float64),
    so a sub-series holding them gives bit-identical values.
    """
    tq = np.asarray(t_query, dtype=np.int64)
    out = np.full(tq.shape, np.nan)
    if series.t.size == 0:
        return out
    ts = series.t
    # interpolate on offsets to keep float precision of the ns stamps
    t0 = ts[0]
    vals = np.interp((tq - t0).astype(float), (ts - t0).astype(float), series.v)
    j = np.searchsorted(ts, tq)
    jl = np.clip(j - 1, 0, ts.size - 1)
    jr = np.clip(j, 0, ts.size - 1)
    near = np.minimum(np.abs(tq - ts[jl]), np.abs(ts[jr] - tq))
    inside = (tq >= ts[0]) & (tq <= ts[-1])
    ok = inside & (near <= tolerance_ns)
    if max_span_ns is not None:
        # bracket: last sample <= t and first sample >= t (the same one on an exact hit)
        jle = np.clip(np.searchsorted(ts, tq, side='right') - 1, 0, ts.size - 1)
        ok &= (ts[jr] - ts[jle]) <= max_span_ns
    out[ok] = vals[ok]
    return out


def check_rolling_radius(r, name: str = 'rolling_radius_m') -> float:
    """``r`` [m] if it is a usable rolling radius (finite, > 0), else AnalysisError naming
    ``name`` (replay, calibrate and estimate give this one reason)."""
    try:
        ok = math.isfinite(r) and r > 0
    except TypeError:
        ok = False
    if not ok:
        raise AnalysisError(f'{name} must be > 0 m (finite), got {r}', name)
    return r


def slip_series(omega, v_ground, rolling_radius_m) -> np.ndarray:
    """Slip [-] per sample (:func:`tire_traction.analysis.slip.slip_ratio_array`); NaN unless
    the status is OK."""
    s, status = _slip.slip_ratio_array(np.asarray(omega, dtype=float),
                                       np.asarray(v_ground, dtype=float), rolling_radius_m)
    ok = np.asarray(status) == int(_slip.SlipStatus.OK)
    return np.where(ok, np.asarray(s, dtype=float), np.nan)


def _working(f, vg, config: SegmentationConfig) -> np.ndarray:
    """Step 2: plough in the ground and tractor moving (NaN speed does not veto)."""
    return (f >= config.force_threshold_n) & ~(vg < config.min_speed_m_s)


class _PassTracker:
    """Step 3, incrementally: consumes force stamps in order with their working flags and
    returns the closed passes as (first, last) working stamps [ns]."""

    def __init__(self, config: SegmentationConfig):
        self.gap = int(config.max_gap_s * 1e9)
        self.min_len = int(config.min_pass_s * 1e9)
        self.first: Optional[int] = None   #: open stretch: first working stamp
        self.last: Optional[int] = None    #: open stretch: last working stamp

    def _close(self, out):
        if self.last - self.first >= self.min_len:
            out.append((self.first, self.last))
        self.first = self.last = None

    def feed(self, t, working) -> List[Tuple[int, int]]:
        out: List[Tuple[int, int]] = []
        wt = t[working]
        if wt.size == 0:
            return out
        brk = np.flatnonzero(np.diff(wt) > self.gap)
        for a, b in zip([0] + (brk + 1).tolist(), brk.tolist() + [wt.size - 1]):
            ta, tb = int(wt[a]), int(wt[b])
            if self.last is not None and ta - self.last > self.gap:
                self._close(out)
            if self.first is None:
                self.first = ta
            self.last = tb
        return out

    def expire(self, known_until: int) -> List[Tuple[int, int]]:
        """Every force sample stamped <= ``known_until`` has been fed: close the open stretch
        if the next working sample can only come more than ``max_gap_s`` after it."""
        out: List[Tuple[int, int]] = []
        if self.last is not None and known_until - self.last >= self.gap:
            self._close(out)
        return out

    def close(self) -> List[Tuple[int, int]]:
        out: List[Tuple[int, int]] = []
        if self.last is not None:
            self._close(out)
        return out


def detect_passes(force: Series, ground: Optional[Series],
                  config: SegmentationConfig) -> List[Tuple[int, int]]:
    """Passes as (first, last) indices into ``force`` (inclusive) of their working samples,
    before trimming."""
    if force.t.size == 0:
        return []
    vg = np.full(force.t.shape, np.nan)
    if ground is not None and ground.t.size:
        vg = interpolate_at(ground, force.t, int(config.align_tolerance_s * 1e9),
                            config._max_span_ns())
    tracker = _PassTracker(config)
    spans = tracker.feed(force.t, _working(force.v, vg, config)) + tracker.close()
    return [(int(np.searchsorted(force.t, a)), int(np.searchsorted(force.t, b)))
            for a, b in spans]


def trimmed_indices(force: Series, first: int, last: int,
                    config: SegmentationConfig) -> np.ndarray:
    """Indices of the force samples of a pass after trimming its ends."""
    t_a, t_b = int(force.t[first]), int(force.t[last])
    if config.trim_fraction > 0:
        cut = int(round((t_b - t_a) * config.trim_fraction))
    else:
        cut = int(round(config.trim_s * 1e9))
    t0, t1 = t_a + cut, t_b - cut
    if t1 < t0:
        return np.zeros(0, dtype=np.int64)
    lo = int(np.searchsorted(force.t, t0, side='left'))
    hi = int(np.searchsorted(force.t, t1, side='right'))
    return np.arange(lo, hi, dtype=np.int64)


def window_slices(count: int, windows: int) -> List[slice]:
    """``windows`` consecutive slices of ``count`` samples, sizes differing by at most one
    (the numpy.array_split rule)."""
    if count < windows:
        raise SegmentationError(f'{count} samples cannot make {windows} windows')
    base, extra = divmod(count, windows)
    out, a = [], 0
    for j in range(windows):
        b = a + base + (1 if j < extra else 0)
        out.append(slice(a, b))
        a = b
    return out


def point_statistics(window_means) -> Tuple[float, float, float]:
    """(mean, standard error, 95 % CI half-width) of n_i window means [their unit].

    SE = std(ddof=1)/√n_i; half-width = t(0.975, n_i − 1)·SE.
    """
    w = np.asarray(window_means, dtype=float)
    w = w[np.isfinite(w)]
    n = w.size
    if n == 0:
        return math.nan, math.nan, math.nan
    mean = float(np.mean(w))
    if n < 2:
        return mean, math.nan, math.nan
    se = float(np.std(w, ddof=1) / math.sqrt(n))
    return mean, se, float(stats.t.ppf(0.975, n - 1) * se)


@dataclass
class PassResult:
    """One pass: its span, its n_i window measurements and the point statistics (SI)."""

    index: int                      #: 0-based pass number in the run
    start_ns: int                   #: first working sample
    end_ns: int                     #: last working sample
    trim_start_ns: int = 0
    trim_end_ns: int = 0
    samples: int = 0                #: force samples after trimming
    skipped: bool = False
    reason: str = ''
    window_force_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    window_slip: np.ndarray = field(default_factory=lambda: np.zeros(0))
    window_efficiency: np.ndarray = field(default_factory=lambda: np.zeros(0))
    slip: float = math.nan          #: [-] mean of the window slips
    slip_standard_error: float = math.nan
    measured_net_traction_n: float = math.nan  #: [N]
    standard_error_n: float = math.nan          #: [N]
    ci95_halfwidth_n: float = math.nan        #: [N]
    n: int = 0
    efficiency: float = math.nan    #: [-] measured, NaN without torque
    efficiency_standard_error: float = math.nan
    efficiency_ci95_halfwidth: float = math.nan
    ground_speed_m_s: float = math.nan


@dataclass
class SegmentationResult:
    passes: List[PassResult]
    warnings: List[str]
    has_torque: bool = False
    #: streaming counters: samples received / dropped / duplicates / late per signal name,
    #: ``peak_buffered`` (most samples held at once), ``reorder_horizon_s``
    stats: Dict[str, object] = field(default_factory=dict)

    @property
    def points(self) -> List[PassResult]:
        """The usable passes (the experimental points)."""
        return [p for p in self.passes if not p.skipped]


def _pass_result(k: int, force: Series, om, vg, tq, i0: int, i1: int,
                 config: SegmentationConfig, warnings: List[str]) -> PassResult:
    """Steps 4–6 for the pass whose first / last working samples are ``force`` samples i0 / i1.

    ``om``, ``vg``, ``tq``: ω [rad/s], v [m/s], T [N·m] aligned with every ``force`` sample
    (NaN where not available)."""
    n_win = int(config.windows)
    pr = PassResult(k, int(force.t[i0]), int(force.t[i1]))
    idx = trimmed_indices(force, i0, i1, config)
    pr.samples = int(idx.size)
    if idx.size:
        pr.trim_start_ns, pr.trim_end_ns = int(force.t[idx[0]]), int(force.t[idx[-1]])
    if idx.size < n_win:
        pr.skipped = True
        pr.reason = (f'{idx.size} samples after trimming, fewer than the {n_win} windows')
        warnings.append(f'pass {k + 1} skipped: {pr.reason}')
        return pr
    f = force.v[idx]
    om = om[idx]
    vg = vg[idx]
    s = slip_series(om, vg, config.rolling_radius_m)
    eta = np.full(f.shape, np.nan)
    tq = tq[idx]
    p_in = tq * om
    good = np.isfinite(p_in) & (p_in > 0) & np.isfinite(vg)
    eta[good] = f[good] * vg[good] / p_in[good]
    wf, ws, we = [], [], []
    for sl in window_slices(idx.size, n_win):
        wf.append(float(np.mean(f[sl])))
        ss = s[sl]
        ws.append(float(np.mean(ss[np.isfinite(ss)])) if np.isfinite(ss).any() else math.nan)
        ee = eta[sl]
        we.append(float(np.mean(ee[np.isfinite(ee)])) if np.isfinite(ee).any() else math.nan)
    pr.window_force_n = np.array(wf)
    pr.window_slip = np.array(ws)
    pr.window_efficiency = np.array(we)
    if not np.isfinite(pr.window_slip).any():
        pr.skipped = True
        pr.reason = 'no valid slip (wheel/ground speed missing, standstill, skid or reversing)'
        warnings.append(f'pass {k + 1} skipped: {pr.reason}')
        return pr
    nbad = int(np.count_nonzero(~np.isfinite(pr.window_slip)))
    if nbad:
        warnings.append(f'pass {k + 1}: {nbad} window(s) without valid slip')
    (pr.measured_net_traction_n, pr.standard_error_n,
     pr.ci95_halfwidth_n) = point_statistics(pr.window_force_n)
    pr.slip, pr.slip_standard_error, _ = point_statistics(pr.window_slip)
    pr.n = n_win
    vv = vg[np.isfinite(vg)]
    pr.ground_speed_m_s = float(np.mean(vv)) if vv.size else math.nan
    if np.isfinite(pr.window_efficiency).sum() >= 2:
        (pr.efficiency, pr.efficiency_standard_error,
         pr.efficiency_ci95_halfwidth) = point_statistics(pr.window_efficiency)
    return pr


# ----------------------------------------------------------------------------- streaming
_EMPTY_T = np.zeros(0, dtype=np.int64)
_EMPTY_V = np.zeros(0, dtype=np.float64)


class StreamingSegmenter:
    """The segmentation rule on samples arriving in storage order, in bounded memory.

    Usage::

        seg = StreamingSegmenter(config)
        for signal, stamp_ns, value in samples:      # FORCE, GROUND, WHEEL or TORQUE
            seg.add(signal, stamp_ns, value)
        result = seg.finish()                        # SegmentationResult or SegmentationError

    Values: force [N], ground speed [m/s], wheel angular speed ω [rad/s], axle torque [N·m].
    For speed, :meth:`appenders` gives the three ``array.append`` methods of the arrival
    buffer; the caller then calls :meth:`process` every few thousand samples.

    Memory: the arrival buffer (until :meth:`process`), ``reorder_horizon_s`` of samples not
    yet settled, the force samples of the open pass (5 floats each: stamp, F, ω, v, T) and
    the few wheel / ground / torque samples that bracket force samples not aligned yet. A
    wheel / ground / torque dropout holds the force samples that follow it for at most
    ``max_interp_gap_s``. Nothing grows with the length of the run; the closed passes keep
    only their :class:`PassResult`.
    """

    def __init__(self, config: Optional[SegmentationConfig] = None, process_every: int = 8192):
        self.config = (config or SegmentationConfig()).validate()
        c = self.config
        self._tol = int(c.align_tolerance_s * 1e9)
        self._span = c._max_span_ns()
        self._horizon = int(round(c.reorder_horizon_s * 1e9))
        self._every = int(process_every)
        self._in_sig = array('b')
        self._in_t = array('q')
        self._in_v = array('d')
        self._max = -_FAR                  # newest finite stamp seen
        self._bound = -_FAR                # samples stamped < _bound are settled
        self._uns = [(_EMPTY_T, _EMPTY_V) for _ in range(4)]     # not settled, sorted
        self._aux: Dict[int, Series] = {s: Series(_EMPTY_T, _EMPTY_V)
                                        for s in (GROUND, WHEEL, TORQUE)}
        self._force = (_EMPTY_T, _EMPTY_V)   # settled force samples not aligned yet
        self._chunks: List[Tuple[np.ndarray, ...]] = []   # aligned force: (t, F, ω, v, T)
        self._tracker = _PassTracker(c)
        self.received = [0, 0, 0, 0]       #: samples received per signal (incl. non-finite)
        self.dropped = [0, 0, 0, 0]        #: non-finite values
        self.duplicates = [0, 0, 0, 0]     #: repeated stamps
        self.late = [0, 0, 0, 0]           #: older than the reorder horizon
        self.kept = [0, 0, 0, 0]           #: settled samples
        self.passes: List[PassResult] = []
        self._pass_warnings: List[str] = []
        #: warnings of whatever fed the segmenter (a bag reader's): a SegmentationError from
        #: :meth:`finish` carries them, before the segmenter's own, in its ``warnings``
        self.input_warnings: List[str] = []
        self.peak_buffered = 0             #: most samples held at once (after a process)
        self._done = False

    # input -------------------------------------------------------------------
    def appenders(self):
        """(signal.append, stamp.append, value.append) of the arrival buffer."""
        return self._in_sig.append, self._in_t.append, self._in_v.append

    def add(self, signal: int, stamp_ns: int, value: float):
        self._in_sig.append(signal)
        self._in_t.append(stamp_ns)
        self._in_v.append(value)
        if len(self._in_t) >= self._every:
            self.process()

    def extend(self, signals, stamps, values):
        """Feed numpy arrays (arrival order) of signal codes, stamps [ns] and values."""
        self.process()
        self._ingest(np.asarray(signals, dtype=np.int8), np.asarray(stamps, dtype=np.int64),
                     np.asarray(values, dtype=np.float64))
        self._advance(False)

    def count(self, signal: int) -> int:
        """Samples of ``signal`` received up to the last :meth:`process` (incl. non-finite)."""
        return self.received[signal]

    @property
    def buffered(self) -> int:
        """Samples held now (arrival buffer, reorder buffer, open pass, alignment)."""
        return (len(self._in_t) + sum(u[0].size for u in self._uns) + self._force[0].size
                + sum(a.t.size for a in self._aux.values())
                + sum(c[0].size for c in self._chunks))

    # pipeline ----------------------------------------------------------------
    def process(self):
        """Settle, align and segment what has arrived; close the passes that are over."""
        if len(self._in_t):
            sig = np.array(self._in_sig, dtype=np.int8)
            t = np.array(self._in_t, dtype=np.int64)
            v = np.array(self._in_v, dtype=np.float64)
            del self._in_sig[:], self._in_t[:], self._in_v[:]
            self._ingest(sig, t, v)
        self._advance(False)

    def _ingest(self, sig, t, v):
        if sig.shape != t.shape or t.shape != v.shape:
            raise AnalysisError('signals, stamps and values differ in length')
        if t.size == 0:
            return
        for s, n in enumerate(np.bincount(sig, minlength=4)[:4].tolist()):
            self.received[s] += n
        fin = np.isfinite(v)
        if not fin.all():
            for s, n in enumerate(np.bincount(sig[~fin], minlength=4)[:4].tolist()):
                self.dropped[s] += n
            sig, t, v = sig[fin], t[fin], v[fin]
            if t.size == 0:
                return
        # late: more than the horizon older than the newest stamp seen before it
        runmax = np.maximum.accumulate(t)
        before = np.empty_like(runmax)
        before[0] = self._max
        np.maximum(runmax[:-1], self._max, out=before[1:])
        late = t < before - self._horizon
        if late.any():
            for s, n in enumerate(np.bincount(sig[late], minlength=4)[:4].tolist()):
                self.late[s] += n
            keep = ~late
            sig, t, v = sig[keep], t[keep], v[keep]
        self._max = max(self._max, int(runmax[-1]))
        for s in Signal.segmented():
            m = sig == s
            if m.any():
                ut, uv = self._uns[s]
                self._uns[s] = (np.concatenate((ut, t[m])), np.concatenate((uv, v[m])))

    def _settle(self, bound: int):
        """Move every sample stamped < bound to the settled series (sorted, first of repeated
        stamps kept). Later arrivals cannot be stamped < bound (they would be late)."""
        for s in Signal.segmented():
            ut, uv = self._uns[s]
            if ut.size == 0:
                continue
            if ut.size > 1 and not np.all(ut[1:] >= ut[:-1]):
                order = np.argsort(ut, kind='stable')
                ut, uv = ut[order], uv[order]
            k = int(np.searchsorted(ut, bound, side='left'))
            if k == 0:
                self._uns[s] = (ut, uv)
                continue
            st, sv = ut[:k], uv[:k]
            self._uns[s] = (ut[k:], uv[k:])
            if st.size > 1:
                keep = np.ones(st.size, dtype=bool)
                keep[1:] = st[1:] != st[:-1]
                nd = int(st.size - np.count_nonzero(keep))
                if nd:
                    self.duplicates[s] += nd
                    st, sv = st[keep], sv[keep]
            self.kept[s] += int(st.size)
            if s == FORCE:
                ft, fv = self._force
                self._force = (np.concatenate((ft, st)), np.concatenate((fv, sv)))
            else:
                a = self._aux[s]
                self._aux[s] = Series(np.concatenate((a.t, st)), np.concatenate((a.v, sv)))

    def _aligned_until(self, bound: int) -> int:
        """Force samples stamped <= this are alignable now: their ω, v, T cannot change."""
        p = bound - 1
        for a in self._aux.values():
            if a.t.size == 0:
                continue          # no sample before `bound`: no left neighbour, NaN for good
            last = int(a.t[-1])
            # a force stamp t in (last, bound) needs the next sample (>= bound) when it is
            # within the tolerance of `last`, or near `bound`; not if the gap is over the span
            if self._span is not None and bound - last > self._span:
                p = min(p, max(last, bound - self._tol - 1))
            else:
                p = min(p, last)
        return p

    def _advance(self, final: bool):
        bound = _FAR if final else self._max - self._horizon
        if bound > self._bound:
            self._settle(bound)
            self._bound = bound
        bound = self._bound
        until = _FAR if final else self._aligned_until(bound)
        ft, fv = self._force
        k = int(np.searchsorted(ft, until, side='right'))
        closed: List[Tuple[int, int]] = []
        if k:
            t, f = ft[:k], fv[:k]
            self._force = (ft[k:], fv[k:])
            tol, span = self._tol, self._span
            om = interpolate_at(self._aux[WHEEL], t, tol, span)
            vg = interpolate_at(self._aux[GROUND], t, tol, span)
            tq = interpolate_at(self._aux[TORQUE], t, tol, span)
            self._chunks.append((t, f, om, vg, tq))
            closed += self._tracker.feed(t, _working(f, vg, self.config))
        closed += self._tracker.expire(until)
        for a, b in closed:
            self._close_pass(a, b)
        # drop what no future pass or alignment can need
        first = self._tracker.first
        if first is None:
            self._chunks = []
        else:
            while self._chunks and int(self._chunks[0][0][-1]) < first:
                self._chunks.pop(0)
            if self._chunks and int(self._chunks[0][0][0]) < first:
                c = self._chunks[0]
                j = int(np.searchsorted(c[0], first))
                self._chunks[0] = tuple(x[j:] for x in c)
        q = int(self._force[0][0]) if self._force[0].size else bound
        for s, a in self._aux.items():
            j = int(np.searchsorted(a.t, q, side='right')) - 1
            if j > 0:
                self._aux[s] = Series(a.t[j:], a.v[j:])
        self.peak_buffered = max(self.peak_buffered, self.buffered)

    def _close_pass(self, first: int, last: int):
        cs = [c for c in self._chunks if int(c[0][-1]) >= first and int(c[0][0]) <= last]
        t, f, om, vg, tq = (np.concatenate([c[i] for c in cs]) for i in range(5))
        force = Series(t, f)
        i0 = int(np.searchsorted(t, first))
        i1 = int(np.searchsorted(t, last))
        self.passes.append(_pass_result(len(self.passes), force, om, vg, tq, i0, i1,
                                        self.config, self._pass_warnings))

    # output ------------------------------------------------------------------
    def finish(self) -> SegmentationResult:
        """Flush everything, close the last pass; the run's SegmentationResult.

        Raises SegmentationError (as :func:`segment_run`) when a signal has no finite sample,
        no pass is found or all passes are unusable; its ``warnings`` are
        :attr:`input_warnings` and the segmenter's (late, non-finite, skipped passes), the
        causes a caller prints before the error."""
        if not self._done:
            self.process()
            self._advance(True)
            for a, b in self._tracker.close():
                self._close_pass(a, b)
            self._chunks = []
            self._done = True
        c = self.config
        warnings: List[str] = []
        for s in (FORCE, GROUND, WHEEL):
            name = _SIGNAL_NAMES[s]
            if self.dropped[s]:
                warnings.append(f'{name}: {self.dropped[s]} non-finite sample(s) dropped')
            if self.duplicates[s]:
                warnings.append(f'{name}: {self.duplicates[s]} sample(s) with a repeated stamp '
                                'dropped')
            if self.late[s]:
                warnings.append(f'{name}: {self.late[s]} sample(s) stamped more than '
                                f'{c.reorder_horizon_s:g} s before the newest stamp already read '
                                'dropped (out of order beyond the reorder horizon)')

        def fail(msg):
            # the warnings that explain the error travel with it (the CLIs print them first)
            err = SegmentationError(msg)
            err.warnings = tuple(dict.fromkeys(list(self.input_warnings) + warnings
                                               + self._pass_warnings))
            return err

        if self.kept[FORCE] == 0:
            raise fail('no finite drawbar force samples' + self._why_none(FORCE))
        if self.kept[WHEEL] == 0:
            raise fail('no finite wheel speed samples' + self._why_none(WHEEL))
        if self.kept[GROUND] == 0:
            raise fail('no finite ground speed samples' + self._why_none(GROUND))
        passes = self.passes
        if not passes:
            raise fail(
                f'no pass found: no stretch of at least {c.min_pass_s:g} s with drawbar force '
                f'>= {c.force_threshold_n:g} N and ground speed >= {c.min_speed_m_s:g} m/s')
        warnings += self._pass_warnings
        names = tuple(s.name.lower() for s in Signal.segmented())
        st = {'received': dict(zip(names, self.received)),
              'dropped': dict(zip(names, self.dropped)),
              'duplicates': dict(zip(names, self.duplicates)),
              'late': dict(zip(names, self.late)),
              'peak_buffered': self.peak_buffered, 'reorder_horizon_s': c.reorder_horizon_s}
        result = SegmentationResult(list(passes), warnings, has_torque=any(
            math.isfinite(p.efficiency) for p in passes if not p.skipped), stats=st)
        if not result.points:
            raise fail(f'all {len(passes)} pass(es) unusable: '
                       + '; '.join(f'pass {p.index + 1}: {p.reason}' for p in passes))
        return result

    def _why_none(self, s: int) -> str:
        """Why a signal has no sample left (late ones: the reorder horizon)."""
        if self.late[s]:
            return (f' ({self.late[s]} of {self.received[s]} received were stamped more than '
                    f'{self.config.reorder_horizon_s:g} s before the newest stamp read: out of '
                    'order beyond the reorder horizon, e.g. logged long after their stamps)')
        if self.received[s]:
            return f' ({self.received[s]} received, none finite)'
        return ''


def segment_run(force_t, force_n, ground_t, ground_m_s, wheel_t, wheel_rad_s,
                torque_t=None, torque_nm=None,
                config: Optional[SegmentationConfig] = None,
                chunk: int = 1 << 16) -> SegmentationResult:
    """Segment a run held in arrays into points (the :class:`StreamingSegmenter`, fed in
    stamp order ``chunk`` samples at a time).

    force_t, ground_t, wheel_t, torque_t: header stamps [ns]; force_n [N]; ground_m_s [m/s];
    wheel_rad_s: wheel angular speed ω [rad/s]; torque_nm: axle torque [N·m] or None.
    Raises SegmentationError when no pass is usable.
    """
    seg = StreamingSegmenter(config)
    series = [(FORCE, force_t, force_n), (GROUND, ground_t, ground_m_s),
              (WHEEL, wheel_t, wheel_rad_s)]
    if torque_t is not None and torque_nm is not None:
        series.append((TORQUE, torque_t, torque_nm))
    ts, vs, ss = [], [], []
    for code, t, v in series:
        t = np.asarray(t, dtype=np.int64).ravel()
        v = np.asarray(v, dtype=float).ravel()
        if t.shape != v.shape:
            raise SegmentationError(f'stamps and values differ in length: {t.size} vs {v.size}')
        ts.append(t)
        vs.append(v)
        ss.append(np.full(t.size, code, dtype=np.int8))
    t, v, s = np.concatenate(ts), np.concatenate(vs), np.concatenate(ss)
    order = np.argsort(t, kind='stable')       # stamp order; input order among equal stamps
    t, v, s = t[order], v[order], s[order]
    for a in range(0, t.size, chunk):
        seg.extend(s[a:a + chunk], t[a:a + chunk], v[a:a + chunk])
    return seg.finish()
