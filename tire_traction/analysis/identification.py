"""Online soil identification: the estimator learns the field's soil values as the tractor
works it (``identify.*`` parameters; ``tire-traction calibrate BAG --online`` runs the same
code over a bag).  See docs/identification.md for the method, the choices and the
validation numbers.

Method
------
1. **Passes.** The raw samples the estimation core already has (drawbar force [N], ground
   speed [m/s], wheel omega [rad/s], optionally axle torque [N m]) go, as they arrive, into a
   three-array buffer (three ``array.append`` calls per sample); every ``process_period_s``
   (60 s) or ``process_every`` (8192) samples the buffer is handed to the
   :class:`~tire_traction.analysis.segmentation.StreamingSegmenter` -- the replay's and
   ``calibrate``'s pass / window rule, in bounded memory.  Headland turns carry no plowing
   force and never make a pass (force threshold, gap rule); standstills neither (speed rule).
2. **Sliding window.** Each usable pass is one point (slip s_i, mean pull d_i, SE_i).  When
   a pass closes, the points of the passes that ended at most ``identify.window_s`` before it
   (stamp time) are refitted: the selected parameters theta minimise
   chi^2 = sum ((F_N(s_i; theta) - d_i) / SE_i)^2 -- ``calibrate``'s problem, bounds
   (:func:`~tire_traction.analysis.calibration.parameter_bounds`) and variable scaling --
   by MINPACK Levenberg-Marquardt (``scipy.optimize.leastsq``) projected onto the bounds and
   started from the previous determined estimate (TRF, ``calibrate``'s own solver, when it
   fails).  The 95 % intervals, the no-dof / no-influence / collinear / at-bound /
   interval-spanning-the-range checks are ``calibrate``'s
   (:func:`~tire_traction.analysis.calibration.assess_fit`).  With a window longer than the
   run, the final estimate is ``calibrate``'s fit of the same passes.
3. **Identifiability gates** before any fit: at least p + 1 usable passes for p parameters
   (a degree of freedom for the interval) and at least p distinct slip levels (passes
   closer than ``identify.min_slip_step_pct`` in slip are one level: repeating a slip
   repeats the same equation).  Failing a gate, or an ill-posed fit, leaves the estimate
   *undetermined*: it says why, and the prior values stay in use.
4. **Outliers.** Pass points are screened by studentised residuals with a robust scale:
   t_i = r_i / (sigma sqrt(1 - h_ii)), r_i the weighted residual, h_ii the leverage of the
   fit's Jacobian, sigma = max(1, 1.4826 median |r|) (1 SE at least: a pass within its own
   SE is never an outlier); the pass with the largest |t_i| above
   ``identify.outlier_threshold`` (4) is set aside and the fit repeated, at most 20 % of the
   window's passes, only with at least p + 3 passes.  Set-aside passes are reported and
   reconsidered at every refit.
5. **Use.** :meth:`OnlineIdentifier.params_for_prediction` is the prior until every
   parameter is determined, then (``identify.apply``) the prior with the identified values.

Time lines: stamps are the samples' header stamps; :meth:`OnlineIdentifier.on_clock_jump`
(a bag played in a loop, a simulator reset) closes what the old time line holds and starts a
new segmenter whose stamps continue the identifier's time line, so nothing is mixed across
the jump and the passes already used are kept.

No ROS import; the estimation core (:mod:`tire_traction.estimator.core`) calls the methods
listed in docs/identification.md, "Wiring into the core".
"""
from __future__ import annotations

import math
import time
from array import array
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Deque, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy import optimize

from ..config import PARAMETERS, IdentifySettings, identify_settings, to_si, validate
from ..errors import (AnalysisError, CalibrationError, ModelError, ParameterError,
                      SegmentationError)
from .advice import SlipOptimum, optimal_slip
from .calibration import (DEFAULT_FIT, FitProblem, Predictor, assess_fit, fit_least_squares,
                          parameter_bounds)
from .segmentation import (FORCE, GROUND, TORQUE, WHEEL, PassResult, SegmentationConfig,
                           StreamingSegmenter)

__all__ = ["OnlineIdentifier", "Estimate", "ParameterEstimate", "HistoryEntry",
           "SoilPredictor", "fit_kind", "joint_state_fields", "slip_levels",
           "run_online", "pass_uncertainty", "FORCE", "GROUND", "WHEEL", "TORQUE",
           "MAX_OUTLIER_FRACTION"]

#: at most this fraction of the window's passes is set aside as outliers
MAX_OUTLIER_FRACTION = 0.2
_MAX_HISTORY = 10_000          # history entries kept (one per refit)
_LINE_GAP_NS = 1_000_000_000   # a new time line starts this long after the old one

#: paper-unit name -> (SIParameters field, factor): to_si's conversion of the parameters an
#: online fit usually selects; checked against to_si when a SoilPredictor is built (a
#: mismatch switches the fast path off, never gives a different number)
_SI_FIELDS = {
    "soil.cohesion_kpa": ("cohesion", 1e3),
    "soil.shear_modulus_m": ("shear_modulus", 1.0),
    "soil.cone_index_kpa": ("cone_index", 1e3),
    "soil.friction_angle_deg": ("friction_angle", math.pi / 180.0),
    "soil.k": ("k", 1e3),
    "soil.n": ("n", 1.0),
}


def fit_kind(params: Mapping[str, Any]) -> str:
    """The model kind a parameter set predicts with, as ``calibrate`` names it:
    ``model.kind``, with ``semi_empirical`` resolved to ``model.deformation``."""
    p = validate(params, allow_unknown=True)
    k = p["model.kind"]
    return p["model.deformation"] if k == "semi_empirical" else k


def slip_levels(slips, step: float) -> int:
    """Distinct slip levels [count]: sorted slips split where neighbours differ by more than
    ``step`` [-]."""
    s = np.sort(np.asarray(slips, dtype=float))
    if s.size == 0:
        return 0
    return int(1 + np.count_nonzero(np.diff(s) > step))


class SoilPredictor(Predictor):
    """:class:`~tire_traction.analysis.calibration.Predictor` (one wheel, one model kind)
    with a fast path for a fixed list of fitted parameters: ``predict_theta(theta, slip)``
    changes the SI fields of those parameters directly (no validation per evaluation: the
    fit's bounds keep each value in its range) and re-parametrises the solved model
    (``with_parameters``: no contact solve for c, phi, K, CI) -- ~30 us per evaluation
    instead of ~140 us.  Falls back to the generic path for a parameter without a known SI
    field."""

    def __init__(self, params: Mapping[str, Any], kind: str, names: Sequence[str]):
        super().__init__(params, kind)
        self.base = validate(params)
        self.names = tuple(names)
        self._si0 = to_si(self.base)
        self._fields = self._check_fields()

    def _check_fields(self):
        out = []
        for n in self.names:
            f = _SI_FIELDS.get(n)
            if f is None:
                return None
            lo, hi = parameter_bounds(n)
            v = 0.5 * (lo + hi)
            p = dict(self.base)
            p[n] = v
            if to_si(p) != self._si0.replace(**{f[0]: v * f[1]}):
                return None
            out.append(f)
        return tuple(out)

    @property
    def fast(self) -> bool:
        """Whether :meth:`predict_theta` takes the fast path."""
        return self._fields is not None

    def predict_theta(self, theta, slip) -> np.ndarray:
        """Net traction [N] at ``slip`` with ``names`` = ``theta`` [paper units]."""
        if self._fields is None:
            p = dict(self.base)
            p.update({n: float(v) for n, v in zip(self.names, theta)})
            return self(validate(p), slip)
        si = self._si0.replace(**{f: float(v) * k for (f, k), v in zip(self._fields, theta)})
        return np.asarray(self._model.with_parameters(si).net_traction(slip), dtype=float)


class _WindowProblem(FitProblem):
    """The window's points as a :class:`~tire_traction.analysis.calibration.FitProblem`,
    with the predictor's fast path where it has one."""

    def __init__(self, predictor, names, base, slip, data, se):
        self.predictor = predictor
        self.names = tuple(names)
        self.base = base
        self.slip, self.data, self.se = slip, data, se
        self.nfev = 0
        self._fast = getattr(predictor, "predict_theta", None) \
            if tuple(getattr(predictor, "names", ())) == self.names else None

    def predict(self, theta, slip=None):
        self.nfev += 1
        s = self.slip if slip is None else slip
        if self._fast is not None:
            return self._fast(theta, s)
        return np.asarray(self.predictor(validate(self.params_at(theta)), s), dtype=float)


def _lm(problem, x0, lo, hi, scale):
    """MINPACK Levenberg-Marquardt in scaled variables x = theta / scale, projected onto
    [lo, hi]; ``calibrate``'s TRF when MINPACK reports a failure.  Returns (theta, ok,
    message)."""
    lo_s, hi_s = lo / scale, hi / scale

    def fun(x):
        return problem.residuals(np.clip(x, lo_s, hi_s) * scale)
    x, _cov, _info, msg, ier = optimize.leastsq(fun, x0 / scale, full_output=True,
                                                epsfcn=1e-12, xtol=1e-10, ftol=1e-10,
                                                maxfev=400)
    if ier in (1, 2, 3, 4):
        return np.clip(np.clip(x, lo_s, hi_s) * scale, lo, hi), True, str(msg)
    res = fit_least_squares(problem, x0, lo, hi, scale)
    return np.clip(res.x * scale, lo, hi), bool(res.success), str(res.message)


@dataclass(frozen=True)
class ParameterEstimate:
    """One identified parameter [its paper unit]."""

    name: str
    value: float                    #: least-squares value (the prior until a fit ran)
    ci95: Tuple[float, float]       #: 95 % interval (cut to the bounds); NaN: undetermined
    determined: bool
    prior: float
    stderr: float = math.nan

    @property
    def unit(self) -> str:
        return PARAMETERS[self.name].unit


@dataclass(frozen=True)
class HistoryEntry:
    """The estimate after one refit (``calibrate --online``'s ``history``)."""

    t_s: float                      #: [s] end of the pass, from the run's first stamp
    pass_number: int                #: 1-based, every pass found (skipped ones included)
    values: Dict[str, float]
    ci95: Dict[str, Tuple[float, float]]
    determined: bool
    passes_used: int

    def as_dict(self) -> dict:
        """The JSON form: ``{t_s, pass, values, ci95, determined, passes_used}``."""
        return {"t_s": self.t_s, "pass": self.pass_number, "values": dict(self.values),
                "ci95": {k: [lo, hi] for k, (lo, hi) in self.ci95.items()},
                "determined": self.determined, "passes_used": self.passes_used}


@dataclass(frozen=True)
class Estimate:
    """The identifier's current state (paper units)."""

    parameters: Dict[str, ParameterEstimate]
    determined: bool                #: every parameter determined, every gate passed
    applied: bool                   #: determined and identify.apply: used for predictions
    passes_used: int                #: points in the fit (after the outlier screening)
    passes_in_window: int           #: usable passes in the window
    passes_seen: int                #: passes found so far (skipped ones included)
    rejected: Tuple[int, ...] = ()  #: pass numbers set aside as outliers
    reason: str = ""                #: why undetermined ('' when determined)
    waiting: bool = True            #: undetermined only for want of passes (not a problem)
    warnings: Tuple[str, ...] = ()
    t_s: float = math.nan           #: [s] end of the newest pass in the fit
    chi2: float = math.nan
    dof: int = 0
    s2: float = math.nan
    optimum: Optional[SlipOptimum] = None   #: best slip for the identified values
    history: Tuple[HistoryEntry, ...] = ()

    def values(self) -> Dict[str, float]:
        return {n: pe.value for n, pe in self.parameters.items()}

    def final_dict(self) -> dict:
        """``{name: {value, ci95: [lo, hi], determined}}`` (NaN for no interval)."""
        return {n: {"value": pe.value, "ci95": [pe.ci95[0], pe.ci95[1]],
                    "determined": pe.determined} for n, pe in self.parameters.items()}

    def diagnostic(self) -> Tuple[int, str, List[Tuple[str, str]]]:
        """The ``/diagnostics`` status ``soil identification``: (level, message, values).
        OK when determined or still waiting for passes, WARN when the passes do not
        determine the parameters (the prior values stay in use)."""
        vals: List[Tuple[str, str]] = []
        for n, pe in self.parameters.items():
            vals += [(n, f"{pe.value:.6g}"), (f"{n}.ci95_low", f"{pe.ci95[0]:.6g}"),
                     (f"{n}.ci95_high", f"{pe.ci95[1]:.6g}"),
                     (f"{n}.determined", str(pe.determined).lower())]
        vals += [("determined", str(self.determined).lower()),
                 ("applied", str(self.applied).lower()),
                 ("passes_used", str(self.passes_used)),
                 ("passes_in_window", str(self.passes_in_window)),
                 ("passes_seen", str(self.passes_seen)),
                 ("rejected_passes", ",".join(map(str, self.rejected))),
                 ("chi2", f"{self.chi2:.6g}"), ("dof", str(self.dof)),
                 ("reason", self.reason)]
        if self.optimum is not None and self.optimum.found:
            vals += [("optimal_slip", f"{self.optimum.slip:.4f}"),
                     ("optimal_efficiency", f"{self.optimum.efficiency:.4f}")]
        if self.determined:
            parts = ", ".join(f"{n} {pe.value:.4g} [{pe.ci95[0]:.4g}, {pe.ci95[1]:.4g}] "
                              f"{pe.unit}" for n, pe in self.parameters.items())
            use = "applied" if self.applied else "not applied (identify.apply is false)"
            return 0, f"identified from {self.passes_used} pass(es), {use}: {parts}", vals
        level = 0 if self.waiting else 1
        return level, f"undetermined, using the configured values: {self.reason}", vals


def joint_state_fields(estimate: Estimate):
    """``~/soil_estimate`` (sensor_msgs/JointState) as (name, position, velocity, effort):
    one entry per parameter (position = estimate, velocity = 95 % low, effort = 95 % high,
    paper units, NaN when undetermined), then ``determined``, ``applied`` (1/0) and
    ``passes`` (the count used) with position = velocity = effort = the value."""
    names, pos, lo, hi = [], [], [], []
    for n, pe in estimate.parameters.items():
        names.append(n)
        pos.append(float(pe.value))
        lo.append(float(pe.ci95[0]))
        hi.append(float(pe.ci95[1]))
    for n, v in (("determined", float(estimate.determined)),
                 ("applied", float(estimate.applied)), ("passes", float(estimate.passes_used))):
        names.append(n)
        pos.append(v)
        lo.append(v)
        hi.append(v)
    return names, pos, lo, hi


@dataclass
class _Point:
    slip: float
    force: float
    se: float
    slip_se: float         # standard error of the pass's mean slip [-] (0 if unknown)
    pass_number: int
    end_ns: int            # in the identifier's time line


@dataclass
class _Fit:
    theta: np.ndarray
    assessment: Any
    kept: List[int]
    rejected: List[int]
    ok: bool
    message: str
    warnings: List[str] = field(default_factory=list)


class OnlineIdentifier:
    """Sliding-window identification of soil parameters from the raw input samples.

    Parameters
    ----------
    prior : mapping
        The model parameters in use (paper units; defaults filled in, validated): the
        starting values, the values kept while undetermined, and everything not identified.
    settings : IdentifySettings or mapping, optional
        :class:`tire_traction.config.IdentifySettings` or a mapping of ``identify.*``
        parameters (validated).
    model : str, optional
        'constant', 'elliptic', 'brixius' or 'wismer_luth' (default: what ``prior`` names,
        :func:`fit_kind`).  Ignored with ``predictor``.
    segmentation : SegmentationConfig, optional
        The pass / window rule (default options; give the node's rolling radius).
    predictor : optional
        What the fit predicts: ``predictor(params, slip) -> net traction [N]`` and, for the
        slip advice, ``predictor.model_at(params)`` -> a model with ``efficiency(s)``
        (a :class:`~tire_traction.analysis.calibration.Predictor`; the tractor's pull
        prediction works the same way).  Default: a :class:`SoilPredictor`.
    process_every, process_period_s, idle_flush_s
        Batching: :meth:`poll` hands the buffer to the segmenter when it holds
        ``process_every`` samples or every ``process_period_s`` [s] of the caller's clock,
        and closes the open pass when no sample came for ``idle_flush_s`` [s].

    Input (hot path: three ``array.append`` per sample, nothing else):
    ``force(stamp_ns, newton)``, ``ground(stamp_ns, m_s)``, ``wheel(stamp_ns, omega_rad_s,
    power_w=nan)`` (power = torque x omega, as the core's wheel decoder gives it), or
    ``feed(code, stamp_ns, value)`` with the segmenter's codes.

    Raises
    ------
    ParameterError, ModelError
        Invalid prior or settings.
    CalibrationError
        A parameter that cannot be identified (not a number, unknown).
    """

    def __init__(self, prior: Mapping[str, Any], settings=None, *, model: Optional[str] = None,
                 segmentation: Optional[SegmentationConfig] = None, predictor=None,
                 process_every: int = 8192, process_period_s: float = 60.0,
                 idle_flush_s: float = 25.0, record: bool = False):
        if settings is None:
            settings = IdentifySettings()
        elif not isinstance(settings, IdentifySettings):
            settings = identify_settings(settings)[0]
        self.settings: IdentifySettings = settings
        self.segmentation = (segmentation or SegmentationConfig()).validate()
        self._every = int(process_every)
        self.process_period_s = float(process_period_s)
        self.idle_flush_s = float(idle_flush_s)
        self._custom_predictor = predictor
        self._model_kind = model
        #: every usable pass (PassResult) when ``record`` (``calibrate --online``'s offline
        #: comparison); not kept otherwise (memory stays bounded by the window)
        self.recorded: Optional[List[PassResult]] = [] if record else None
        self.prior: Dict[str, Any] = {}
        self.kind = ""
        self.names: Tuple[str, ...] = ()
        self._sig = array("b")
        self._t = array("q")
        self._v = array("d")
        a_s, a_t, a_v = self._sig.append, self._t.append, self._v.append
        nan = math.nan

        def force(stamp_ns: int, value: float) -> None:
            a_s(FORCE)
            a_t(stamp_ns)
            a_v(value)

        def ground(stamp_ns: int, value: float) -> None:
            a_s(GROUND)
            a_t(stamp_ns)
            a_v(value)

        def wheel(stamp_ns: int, omega: float, power: float = nan) -> None:
            a_s(WHEEL)
            a_t(stamp_ns)
            a_v(omega)
            if power == power:
                a_s(TORQUE)
                a_t(stamp_ns)
                a_v(power / omega if omega else nan)

        def feed(code: int, stamp_ns: int, value: float) -> None:
            a_s(code)
            a_t(stamp_ns)
            a_v(value)
        self.force, self.ground, self.wheel, self.feed = force, ground, wheel, feed
        self._points: Deque[_Point] = deque()
        self._history: Deque[HistoryEntry] = deque(maxlen=_MAX_HISTORY)
        self._received = [0, 0, 0, 0]
        self._seg = StreamingSegmenter(self.segmentation, process_every=1 << 62)
        self._seen = 0                  # passes of the current segmenter consumed
        self._pass_base = 0             # passes of the earlier segmenters
        self._offset = 0                # current segmenter's stamps -> time line [ns]
        self._line_max: Optional[int] = None
        self._t0: Optional[int] = None
        self._new_line = False
        self._since_flush = 0
        self._poll_n = 0
        self._last_growth: Optional[float] = None
        self._last_process: Optional[float] = None
        self._fit: Optional[_Fit] = None
        self._last_good: Optional[np.ndarray] = None
        self._opt_cache: Tuple[Any, Optional[SlipOptimum]] = (None, None)
        self.cpu = {"segmentation_s": 0.0, "fit_s": 0.0, "fits": 0, "evaluations": 0}
        self.pass_warnings: List[str] = []
        #: ``on_refit(estimate, pass_result)``: called after each refit at a pass end (the
        #: estimation core releases the estimate at a stamp derived from the pass's end)
        self.on_refit: Optional[Callable[["Estimate", PassResult], None]] = None
        self._setup(prior, predictor)
        self._estimate = self._make_estimate(None, [], t_ns=None)

    # ------------------------------------------------------------------ configuration
    def _setup(self, prior, predictor) -> None:
        p = validate(prior)
        kind = self._model_kind or fit_kind(p)
        if predictor is None and kind not in DEFAULT_FIT:
            raise CalibrationError(f"unknown model {kind!r} for identification")
        names = tuple(self.settings.parameters) or tuple(DEFAULT_FIT.get(kind, ()))
        if not names:
            raise CalibrationError("nothing to identify: give identify.parameters")
        bounds = [parameter_bounds(n) for n in names]
        self.prior, self.kind, self.names = p, kind, names
        self._lo = np.array([b[0] for b in bounds])
        self._hi = np.array([b[1] for b in bounds])
        self._theta_prior = np.array([float(p[n]) for n in names])
        margin = 1e-3 * (self._hi - self._lo)
        theta0 = np.clip(self._theta_prior, self._lo + margin, self._hi - margin)
        self._theta0 = theta0
        self._scale = np.where(np.abs(theta0) > 0, np.abs(theta0), self._hi - self._lo)
        self.predictor = predictor if predictor is not None else SoilPredictor(p, kind, names)
        self._last_good = None
        self._opt_cache = (None, None)

    def configure(self, settings) -> bool:
        """New ``identify.*`` settings (live): a new parameter list restarts the estimate
        from the prior; a new window re-selects the kept passes.  Refits; True when the
        estimate changed."""
        if not isinstance(settings, IdentifySettings):
            settings = identify_settings(settings)[0]
        old = self.settings
        self.settings = settings
        if settings.parameters != old.parameters:
            self._setup(self.prior, self._custom_predictor)
        return self._refit_now()

    def set_prior(self, params: Mapping[str, Any], predictor=None) -> bool:
        """The model parameters in use changed (a parameter update of the node): new starting
        and fallback values, a new predictor (a contact solve when the geometry changed).
        Refits the kept passes; True when the estimate changed."""
        if predictor is not None:
            self._custom_predictor = predictor
        self._setup(params, self._custom_predictor)
        return self._refit_now()

    def set_segmentation(self, config: SegmentationConfig) -> bool:
        """A new pass rule (e.g. the node's rolling radius changed): what the old rule holds
        is closed first (:meth:`flush`), then the new rule applies on the same time line."""
        changed = self.flush()
        self.segmentation = config.validate()
        self._seg = StreamingSegmenter(self.segmentation, process_every=1 << 62)
        return changed

    # ------------------------------------------------------------------ input
    def appenders(self):
        """(code.append, stamp.append, value.append) of the arrival buffer (the sink
        interface of :func:`tire_traction.analysis.runs.read_into`)."""
        return self._sig.append, self._t.append, self._v.append

    def extend(self, codes, stamps, values) -> bool:
        """Arrays of samples (arrival order); processed at once.  True: the estimate
        changed."""
        codes = np.asarray(codes, dtype=np.int8)
        stamps = np.asarray(stamps, dtype=np.int64)
        values = np.asarray(values, dtype=np.float64)
        if not (codes.shape == stamps.shape == values.shape):
            raise AnalysisError("codes, stamps and values differ in length")
        changed = self.process()
        return self._process_arrays(codes, stamps, values) or changed

    def count(self, code: int) -> int:
        """Samples of signal ``code`` processed so far (all segmenters)."""
        return self._received[code]

    @property
    def buffered(self) -> int:
        """Samples waiting in the arrival buffer."""
        return len(self._t)

    # ------------------------------------------------------------------ processing
    def poll(self, now_s: Optional[float] = None) -> bool:
        """Call often (each diagnostics period is enough): processes the buffer when it is
        due (``process_every`` samples, or ``process_period_s`` of ``now_s`` [s, the
        caller's steady clock]); closes the open pass when no sample came for
        ``idle_flush_s`` (the end of a bag, inputs stopped).  True when the estimate
        changed."""
        n = len(self._t)
        if n >= self._every:
            self._last_growth = now_s
            self._poll_n = 0
            self._last_process = now_s
            return self.process()
        if now_s is None:
            return False
        if self._last_process is None or now_s < self._last_process:
            self._last_process = now_s          # first call, or the caller's clock went back
            self._last_growth = now_s
        if n > self._poll_n:
            self._poll_n = n
            self._last_growth = now_s
            if now_s - self._last_process >= self.process_period_s:
                self._last_process = now_s
                self._poll_n = 0
                return self.process()
            return False
        if (self._last_growth is not None and now_s - self._last_growth >= self.idle_flush_s
                and (n or self._since_flush)):
            self._poll_n = 0
            self._last_process = now_s
            return self.flush()
        return False

    def process(self) -> bool:
        """Hand the arrival buffer to the segmenter now; refit for every pass that closed.
        True when the estimate changed."""
        if not len(self._t):
            return False
        codes = np.array(self._sig, dtype=np.int8)
        stamps = np.array(self._t, dtype=np.int64)
        values = np.array(self._v, dtype=np.float64)
        del self._sig[:], self._t[:], self._v[:]
        return self._process_arrays(codes, stamps, values)

    def _process_arrays(self, codes, stamps, values) -> bool:
        if stamps.size == 0:
            return False
        t0 = time.thread_time()
        if self._t0 is None:
            self._t0 = int(stamps[0])
        if self._new_line:
            if self._line_max is not None:
                self._offset = self._line_max + _LINE_GAP_NS - int(stamps.min())
            self._new_line = False
        hi = int(stamps.max()) + self._offset
        self._line_max = hi if self._line_max is None else max(self._line_max, hi)
        for s, k in enumerate(np.bincount(codes, minlength=4)[:4].tolist()):
            self._received[s] += k
        self._since_flush += int(stamps.size)
        self._seg.extend(codes, stamps, values)
        self.cpu["segmentation_s"] += time.thread_time() - t0
        return self._collect()

    def flush(self) -> bool:
        """Close the open pass with what has arrived (its last samples settled) and go on
        with a fresh segmenter on the same time line.  True when the estimate changed."""
        changed = self.process()
        t0 = time.thread_time()
        try:
            self.pass_warnings += self._seg.finish().warnings
        except SegmentationError:
            pass                        # nothing usable in this stretch: no pass to add
        self.cpu["segmentation_s"] += time.thread_time() - t0
        changed = self._collect() or changed
        self._pass_base += len(self._seg.passes)
        self._seen = 0
        self._seg = StreamingSegmenter(self.segmentation, process_every=1 << 62)
        self._since_flush = 0
        return changed

    def on_clock_jump(self) -> bool:
        """The stamps went back (bag loop, simulator reset): close the old time line's open
        pass, keep the passes used, and map the next stamps after the old time line's end.
        Call it before the first sample of the new time line.  True when the estimate
        changed."""
        changed = self.flush()
        self._new_line = True
        return changed

    def finish(self) -> "Estimate":
        """End of a run: :meth:`flush`; the final :class:`Estimate`."""
        self.flush()
        return self._estimate

    def _collect(self) -> bool:
        passes = self._seg.passes
        changed = False
        while self._seen < len(passes):
            pr: PassResult = passes[self._seen]
            self._seen += 1
            number = self._pass_base + pr.index + 1
            if pr.skipped or not (math.isfinite(pr.slip)
                                  and math.isfinite(pr.measured_net_traction_n)
                                  and pr.standard_error_n > 0
                                  and math.isfinite(pr.standard_error_n)):
                continue
            end = pr.end_ns + self._offset
            if self.recorded is not None:
                self.recorded.append(pr)
            sse = float(pr.slip_standard_error)
            self._points.append(_Point(float(pr.slip), float(pr.measured_net_traction_n),
                                       float(pr.standard_error_n),
                                       sse if math.isfinite(sse) else 0.0, number, end))
            self._refit(end, number)
            changed = True
            if self.on_refit is not None:
                self.on_refit(self._estimate, pr)
        return changed

    def fit_points(self, slip, force, se, slip_se=None) -> "Estimate":
        """The estimate of these points alone, by the window's fit: the gates (p + 1 points,
        p slip levels), the weights, the outlier screen, ``calibrate``'s intervals and
        identifiability checks -- one point per pass or pass piece: mean slip [-], mean pull
        [N], its SE [N], the slip's SE [-] (0 / None: unknown).  The identifier's own state
        (window, history, estimate) is untouched; the fit starts from the prior."""
        slip_se = np.zeros(len(slip)) if slip_se is None else slip_se
        pts = [_Point(float(s), float(f), float(e),
                      float(ss) if math.isfinite(float(ss)) else 0.0, i + 1, 0)
               for i, (s, f, e, ss) in enumerate(zip(slip, force, se, slip_se))]
        last, self._last_good = self._last_good, None
        try:
            fit = self._solve(pts)
            return self._make_estimate(fit, pts, None)
        finally:
            self._last_good = last

    # ------------------------------------------------------------------ fitting
    def _window(self, t_ns: int) -> List[_Point]:
        lim = t_ns - int(round(self.settings.window_s * 1e9))
        while self._points and self._points[0].end_ns < lim:
            self._points.popleft()
        return [q for q in self._points if q.end_ns >= lim]

    def _refit_now(self) -> bool:
        if not self._points:
            self._estimate = self._make_estimate(None, [], t_ns=None)
            return True
        q = self._points[-1]
        self._refit(q.end_ns, q.pass_number, history=False)
        return True

    def _refit(self, t_ns: int, number: int, history: bool = True) -> None:
        t0 = time.thread_time()
        pts = self._window(t_ns)
        fit = self._solve(pts)
        self._fit = fit
        est = self._make_estimate(fit, pts, t_ns)
        if est.determined:
            self._last_good = fit.theta.copy()
        if history:
            pe = est.parameters
            self._history.append(HistoryEntry(
                est.t_s, number, {n: pe[n].value for n in pe},
                {n: pe[n].ci95 for n in pe}, est.determined, est.passes_used))
            est = replace(est, history=tuple(self._history))
        self._estimate = est
        self.cpu["fit_s"] += time.thread_time() - t0
        self.cpu["fits"] += 1

    def _gates(self, pts) -> str:
        p = len(self.names)
        if len(pts) < p + 1:
            return (f"{len(pts)} pass(es) in the window for {p} parameter(s): at least "
                    f"{p + 1} are needed")
        lv = slip_levels([q.slip for q in pts], self.settings.min_slip_step)
        if lv < p:
            return (f"{lv} distinct slip level(s) in {len(pts)} pass(es) (slips within "
                    f"{self.settings.min_slip_step * 100:g} % count as one) for {p} "
                    f"parameter(s): work at different drafts so the slip varies")
        return ""

    def _fit_points(self, pts, start) -> Tuple[np.ndarray, Any, bool, str, _WindowProblem]:
        """calibrate's weighted least squares of ``pts`` (LM from ``start``), assessed, with
        the weights of :func:`pass_uncertainty` (with ``slip_errors``: slopes at ``start``,
        refitted once with the slopes at the optimum when it lies more than 1 % away, so
        that weights and estimate agree)."""
        slip = np.array([q.slip for q in pts])
        data = np.array([q.force for q in pts])
        se = np.array([q.se for q in pts])
        sse = np.array([q.slip_se for q in pts])
        s = self.settings
        x0 = np.clip(start, self._lo, self._hi)
        nfev = 0
        for _ in range(2 if s.slip_errors else 1):
            slope = None
            if s.slip_errors:
                probe = _WindowProblem(self.predictor, self.names, self.prior, slip, data, se)
                slope = _slope(probe, x0, slip)
                nfev += probe.nfev
            w = pass_uncertainty(data, se, sse, slope, s.se_shrinkage)
            problem = _WindowProblem(self.predictor, self.names, self.prior, slip, data, w)
            theta, ok, msg = _lm(problem, x0, self._lo, self._hi, self._scale)
            nfev += problem.nfev
            # slopes taken within 1 % of the optimum: weights and estimate agree already
            moved = float(np.max(np.abs(theta - x0) / self._scale))
            x0 = theta
            if moved <= _SLOPE_AGREE:
                break
        fa = assess_fit(problem, self.names, theta, self._theta_prior, self._lo, self._hi,
                        self._scale, model=self.kind)
        self.cpu["evaluations"] += nfev + problem.nfev
        return theta, fa, ok, msg, problem

    def _solve(self, pts) -> Optional[_Fit]:
        if self._gates(pts):
            return None
        start = self._last_good if self._last_good is not None else self._theta0
        theta, fa, ok, msg, problem = self._fit_points(pts, start)
        kept = list(range(len(pts)))
        rejected: List[int] = []
        z = self.settings.outlier_threshold
        p = len(self.names)
        max_out = int(MAX_OUTLIER_FRACTION * len(pts))
        while z > 0 and len(rejected) < max_out and len(kept) >= p + 3:
            t = _studentised(fa.jacobian, fa.residuals, None if self.settings.slip_errors
                             else _slip_inflation(problem, theta, [pts[i] for i in kept],
                                                  self.settings.se_shrinkage))
            k = int(np.argmax(np.abs(t)))
            if not abs(t[k]) > z:
                break
            rejected.append(kept.pop(k))
            sub = [pts[i] for i in kept]
            theta, fa, ok, msg, problem = self._fit_points(sub, theta)
        return _Fit(theta, fa, kept, rejected, ok, msg)

    # ------------------------------------------------------------------ results
    def _make_estimate(self, fit: Optional[_Fit], pts, t_ns) -> "Estimate":
        t_s = math.nan if (t_ns is None or self._t0 is None) else (t_ns - self._t0) * 1e-9
        nan2 = (math.nan, math.nan)
        prior = {n: float(self.prior[n]) for n in self.names}
        gate = self._gates(pts) if fit is None else ""
        if fit is None:
            reason = gate or "no pass yet"
            params = {n: ParameterEstimate(n, prior[n], nan2, False, prior[n])
                      for n in self.names}
            waiting = len(pts) < len(self.names) + 1
            return Estimate(params, False, False, 0, len(pts), self.passes_seen, (), reason,
                            waiting, (), t_s, optimum=self._optimum(False, {}),
                            history=tuple(self._history))
        fa = fit.assessment
        kept_pts = [pts[i] for i in fit.kept]
        gate = self._gates(kept_pts)
        params: Dict[str, ParameterEstimate] = {}
        all_ok = True
        for j, n in enumerate(self.names):
            fp = fa.parameters[n]
            ok = (fp.determined and not fp.at_bound and math.isfinite(fp.stderr)
                  and not (fp.ci_low <= fp.lower_bound and fp.ci_high >= fp.upper_bound))
            all_ok &= ok
            # the Wald interval, cut to the bounds (c < 0 or K < 0 is no soil)
            ci = ((max(float(fp.ci_low), fp.lower_bound), min(float(fp.ci_high),
                                                              fp.upper_bound))
                  if ok else nan2)
            params[n] = ParameterEstimate(n, float(fit.theta[j]), ci, ok, prior[n],
                                          float(fp.stderr) if ok else math.nan)
        warnings = list(fa.warnings)
        if not fit.ok:
            warnings.insert(0, f"least squares did not converge: {fit.message}")
        determined = bool(all_ok and fit.ok and not fa.ill_posed and not gate)
        if determined:
            reason = ""
        elif gate:
            reason = gate
        else:
            ill = [w[len("ill-posed: "):] if w.startswith("ill-posed: ") else w
                   for w in warnings if w.startswith(("ill-posed", "least squares"))]
            reason = "; ".join(ill) or "the fit did not determine every parameter"
        rej = tuple(pts[i].pass_number for i in fit.rejected)
        values = {n: params[n].value for n in self.names}
        return Estimate(params, determined, determined and self.settings.apply,
                        len(fit.kept), len(pts), self.passes_seen, rej, reason, False,
                        tuple(warnings), t_s, fa.chi2, fa.dof, fa.s2,
                        self._optimum(determined, values), tuple(self._history))

    def _optimum(self, determined: bool, values: Mapping[str, float]) -> Optional[SlipOptimum]:
        p = dict(self.prior)
        if determined:
            p.update(values)
        key = tuple(float(p[n]) for n in self.names) + (id(self.predictor),)
        if self._opt_cache[0] == key:
            return self._opt_cache[1]
        model_at = getattr(self.predictor, "model_at", None)
        opt = None
        if model_at is not None:
            try:
                opt = optimal_slip(model_at(validate(p)))
            except (ModelError, ParameterError) as exc:
                opt = SlipOptimum(math.nan, math.nan, False, False, str(exc))
        self._opt_cache = (key, opt)
        return opt

    @property
    def estimate(self) -> Estimate:
        """The current :class:`Estimate`."""
        return self._estimate

    @property
    def history(self) -> Tuple[HistoryEntry, ...]:
        """One entry per pass that triggered a refit (at most 10 000 kept)."""
        return tuple(self._history)

    @property
    def passes_seen(self) -> int:
        """Passes found so far, skipped ones included (all segmenters)."""
        return self._pass_base + len(self._seg.passes)

    @property
    def optimum(self) -> Optional[SlipOptimum]:
        """The slip of best tractive efficiency for the identified values (the prior ones
        until determined), for the prior's load."""
        return self._estimate.optimum

    def identified_params(self) -> Dict[str, Any]:
        """The prior with the identified values when determined (else the prior)."""
        p = dict(self.prior)
        if self._estimate.determined:
            p.update(self._estimate.values())
        return p

    def params_for_prediction(self) -> Dict[str, Any]:
        """What the predictions should use: the prior until every parameter is determined,
        then, with ``identify.apply``, the prior with the identified values."""
        return self.identified_params() if self._estimate.applied else dict(self.prior)

    def model_for_advice(self):
        """The model of :meth:`identified_params` -- the one :attr:`optimum` is for, so
        the slip advice's current TE (``predict_one(s)[1]``) lies on the same curve --, or
        None without ``model_at``."""
        model_at = getattr(self.predictor, "model_at", None)
        return None if model_at is None else model_at(validate(self.identified_params()))


_SLOPE_STEP = 1e-4     # slip step of the pull curve's slope [-]
_SLOPE_AGREE = 0.01    # refit with new slopes if the estimate moved more [relative to scale]


def _slope(problem, theta, slip) -> Optional[np.ndarray]:
    """dF_N/ds [N] of the predicted curve at ``slip`` (central differences), None if the
    model has no solution there."""
    up, dn = np.minimum(slip + _SLOPE_STEP, 1.0), np.maximum(slip - _SLOPE_STEP, 0.0)
    try:
        d = (problem.predict(theta, up) - problem.predict(theta, dn)) / (up - dn)
    except (ModelError, ParameterError, FloatingPointError, ZeroDivisionError):
        return None
    return np.where(np.isfinite(d), d, 0.0)


def pass_uncertainty(force, se, slip_se, slope=None, shrinkage: float = 0.5) -> np.ndarray:
    """The standard uncertainty [N] each pass point is weighted by.

    1. **Shrinkage** (``identify.se_shrinkage`` = lambda): each pass's SE comes from its nine
       window means (8 degrees of freedom: E[sigma^2 / SE^2] = 4/3), so weighting by it
       over-trusts the passes whose scatter happened to be small.  Each variance is pulled
       toward the window's pooled model -- SE = r |F| with r the median relative SE (draft
       noise is proportional to the draft) -- SE^2 <- (1 - lambda) SE^2 + lambda (r F)^2; the
       slip SEs likewise toward their median.  lambda = 0: calibrate's weights.
    2. **Slip error** (``slope`` given, ``identify.slip_errors``): the pass's mean slip is
       measured too (radar against encoder); its SE carried through the curve's slope F'
       adds to the variance: u^2 = SE^2 + (F' SE_s)^2 (the effective-variance rule).
    """
    se = np.asarray(se, dtype=float)
    sse = np.asarray(slip_se, dtype=float)
    lam = float(shrinkage)
    if lam > 0.0 and se.size:
        f = np.abs(np.asarray(force, dtype=float))
        ok = f > 0
        r = float(np.median(se[ok] / f[ok])) if ok.any() else 0.0
        se = np.sqrt((1.0 - lam) * se ** 2 + lam * (r * f) ** 2)
        if sse.size:
            sse = np.sqrt((1.0 - lam) * sse ** 2 + lam * float(np.median(sse)) ** 2)
    if slope is None:
        return se
    u = np.sqrt(se ** 2 + (np.asarray(slope, dtype=float) * sse) ** 2)
    return np.where(np.isfinite(u) & (u > 0), u, se)


def _slip_inflation(problem, theta, pts, shrinkage: float = 0.0) -> np.ndarray:
    """u_i / SE_i of :func:`pass_uncertainty` with the slip term (for the outlier screen of
    a fit weighted without it): where the curve is steep (low slip), a slip off by its own
    SE moves the pull by several force SEs -- that is no outlier."""
    s = np.array([q.slip for q in pts])
    se = np.array([q.se for q in pts])
    f = np.array([q.force for q in pts])
    sse = np.array([q.slip_se for q in pts])
    slope = _slope(problem, theta, s)
    if slope is None:
        return np.ones(s.size)
    base = pass_uncertainty(f, se, sse, None, shrinkage)
    return pass_uncertainty(f, se, sse, slope, shrinkage) / base


def _studentised(J, r, inflation=None) -> np.ndarray:
    """r_i / (sigma u_i sqrt(1 - h_ii)): the leverage h of the Jacobian J, sigma =
    max(1, 1.4826 median |r / u|), u the total-uncertainty factor (1 without)."""
    u = np.ones(r.size) if inflation is None else np.asarray(inflation, dtype=float)
    A = np.linalg.pinv(J.T @ J)
    h = np.clip(np.einsum("ij,jk,ik->i", J, A, J), 0.0, 1.0 - 1e-9)
    sigma = max(1.0, 1.4826 * float(np.median(np.abs(r / u))))
    return r / (sigma * u * np.sqrt(1.0 - h))


def run_online(bag, prior: Mapping[str, Any], settings=None, *,
               config: Optional[SegmentationConfig] = None, topics=None, model=None,
               progress=None, record: bool = False, predictor=None):
    """The identifier over a bag: its three signals read by
    :func:`tire_traction.analysis.runs.read_into` in storage order (the segmenter's reorder
    buffer puts them in stamp order), processed every 8192 messages, then
    :meth:`OnlineIdentifier.finish`.  ``predictor``: see :class:`OnlineIdentifier` (e.g. a
    ``calibration.TractorPredictor`` for the tractor level).  Returns ``(identifier, run
    info)``; raises BagError, ParameterError, CalibrationError."""
    from .runs import RunTopics, read_into
    cfg = (config or SegmentationConfig()).validate()
    ident = OnlineIdentifier(prior, settings, model=model, segmentation=cfg, record=record,
                             predictor=predictor)
    info = read_into(ident, bag, topics or RunTopics(), cfg.rolling_radius_m, progress)
    ident.finish()
    return ident, info
