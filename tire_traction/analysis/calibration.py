"""Soil calibration: fit model parameters to a run's experimental points
(``tire-traction calibrate BAG`` is :mod:`tire_traction.cli.calibrate`).

The semi-empirical model needs bevameter soil values (k, n, c, phi, K) that few farms
have; the empirical baselines need the cone index.  This tool estimates the chosen
parameters from a run the user already recorded: the run is read and segmented exactly as
``tire-traction replay`` does it (:func:`read_points`: the replay's streaming reader and
segmentation, :mod:`tire_traction.analysis.runs`: one point per pass = mean net traction of
n_i windows, its standard error SE_i and its slip), and the parameters theta minimise

    chi^2(theta) = sum_i ((F_N(s_i; theta) - d_i) / SE_i)^2

(:func:`scipy.optimize.least_squares`, trust-region reflective, within bounds: the
parameter's allowed range of :data:`tire_traction.config.PARAMETERS`, tightened to plausible
soil values by :data:`PLAUSIBLE_BOUNDS`).

Uncertainty: with J the Jacobian of the weighted residuals at the optimum (central
differences), m points and p parameters, cov = (J^T J)^-1 s^2 with s^2 = chi^2 / (m - p),
and the 95 % interval is theta +- t(0.975, m - p) sqrt(diag cov).  Scaling by s^2 widens the
intervals when the model misses the points by more than their SE (lack of fit).

Honesty checks -- the fit is reported **ill-posed** (``CalibrationResult.ill_posed``, warning
lines on stderr and in the YAML header) rather than returned as confident numbers when:

* fewer passes than parameters + 1 (no degree of freedom left for an interval);
* a parameter has no influence on the predictions (its Jacobian column is zero -- e.g. the
  bevameter parameters in a cone-index baseline);
* parameters are (nearly) collinear: the column-normalised Jacobian is singular (e.g.
  ``soil.cohesion_kpa`` and ``soil.friction_angle_deg`` both enter the model only through
  tau_max, so a traction curve determines one combination of them, not both);
* a fitted value sits at its bound (the data want a value outside the plausible range);
* an interval spans the whole allowed range.

An ill-posed fit still exits 0 (the least-squares optimum inside the bounds is written, with
the warnings as comments in the YAML) -- the exit code says the run was processed, the
warnings say how far to trust it.  Exit 2: bad input (bag, segmentation, parameters, unknown
model or parameter name, ``--out`` exists without ``--force``).

Leave-one-pass-out cross-validation refits without each pass in turn (starting from the full
fit) and predicts the pass left out; its Schunn-Wallach measures show how the calibrated
model does on a pass it has not seen (a perfect fit of nine points with three parameters is
seen for what it is).

See docs/beyond.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np
from scipy import optimize, stats

from ..config import PARAMETERS, build_model, defaults, to_si, validate
from ..errors import CalibrationError, ModelError, ParameterError
from ..model import MODEL_KINDS
from .metrics import goodness_of_fit
from .runs import RunTopics, stream_run
from .segmentation import SegmentationConfig

__all__ = ["CalibrationPoint", "FittedParameter", "CalibrationResult", "CalibrationError",
           "PLAUSIBLE_BOUNDS", "DEFAULT_FIT", "calibrate", "parameter_bounds", "read_points",
           "write_params_yaml", "format_result", "Predictor", "FitAssessment", "assess_fit",
           "TractorPredictor", "segmentation_points", "fit_least_squares"]

#: bounds [paper units] tightened from PARAMETERS to plausible agricultural soil values
#: (Wong, *Theory of Ground Vehicles*, ch. 2 soil tables: c up to ~70 kPa, phi ~10-45 deg,
#: K ~0.5-5 cm; cone index ~0.1-5 MPa; the paper's sandy loam: c = 25 kPa, phi = 32 deg,
#: K = 0.05 m, CI = 970 kPa, k = 55 kPa/cm^n, n = 1.3) -- generous on purpose: a fit that
#: reaches one of them is flagged, not clipped silently.
PLAUSIBLE_BOUNDS: Dict[str, tuple] = {
    "soil.k": (1.0, 1000.0),
    "soil.n": (0.2, 2.5),
    "soil.cohesion_kpa": (0.0, 150.0),
    "soil.friction_angle_deg": (5.0, 50.0),
    "soil.shear_modulus_m": (0.002, 0.3),
    "soil.cone_index_kpa": (50.0, 6000.0),
}

#: what ``--fit`` defaults to per model.  Not c, phi and K together for the semi-empirical
#: model: c and phi enter only through tau_max and are collinear (reported ill-posed).
DEFAULT_FIT: Dict[str, tuple] = {
    "constant": ("soil.cohesion_kpa", "soil.shear_modulus_m"),
    "elliptic": ("soil.cohesion_kpa", "soil.shear_modulus_m"),
    "brixius": ("soil.cone_index_kpa",),
    "wismer_luth": ("soil.cone_index_kpa",),
}

_PENALTY = 1e4          # residual [SE] returned where the model has no solution
_REL_STEP = 1e-4        # central-difference step for the covariance Jacobian [relative]
_NO_INFLUENCE = 1e-7    # Jacobian column norm [SE per 100 % change] below which: no influence
_COLLINEAR = 1e-6       # smallest / largest singular value of the normalised Jacobian
_BOUND_TOL = 1e-6       # [fraction of the range] "at its bound"


@dataclass(frozen=True)
class CalibrationPoint:
    """One experimental point (SI): slip [-], mean net traction [N], its SE [N], n_i.

    Attribute names are those of :class:`tire_traction.analysis.segmentation.PassResult`, so the
    segmentation's points can be passed to :func:`calibrate` directly.
    """

    slip: float
    measured_net_traction_n: float
    standard_error_n: float
    n: int = 9


@dataclass
class FittedParameter:
    """One fitted parameter [its paper unit]."""

    name: str
    initial: float
    value: float
    stderr: float               #: NaN when undetermined (no dof / no influence / collinear)
    ci_low: float
    ci_high: float
    lower_bound: float
    upper_bound: float
    at_bound: bool = False
    determined: bool = True     #: False: no influence or collinear -- the value is arbitrary

    @property
    def unit(self) -> str:
        return PARAMETERS[self.name].unit


@dataclass
class CalibrationResult:
    """What :func:`calibrate` returns (forces in N)."""

    model: str
    fit_names: tuple
    parameters: Dict[str, FittedParameter]
    params: Dict[str, Any]                  #: the full, validated fitted parameter set
    initial_params: Dict[str, Any]
    slip: np.ndarray
    data: np.ndarray
    se: np.ndarray
    n: np.ndarray
    predicted_before: np.ndarray
    predicted_after: np.ndarray
    predicted_cv: Optional[np.ndarray]      #: leave-one-pass-out predictions (None: not run)
    #: metrics.goodness_of_fit at the initial values: r2, pw95ci_percent, mad_n, rmsd_n [N],
    #: msad, rmssd
    before: Dict[str, float]
    after: Dict[str, float]                 #: ... at the fitted values (in-sample)
    cross_validated: Optional[Dict[str, float]]   #: ... of the leave-one-out predictions
    chi2: float
    dof: int
    s2: float                               #: chi^2 / dof (NaN for dof <= 0)
    t_quantile: float
    covariance: Optional[np.ndarray]        #: [paper units^2], fit_names order
    correlation: Optional[np.ndarray]
    ill_posed: bool
    warnings: List[str] = field(default_factory=list)
    success: bool = True
    message: str = ""
    nfev: int = 0

    def summary(self) -> str:
        """The printed report (see :func:`format_result`)."""
        return format_result(self)


# ----------------------------------------------------------------------------- helpers
def parameter_bounds(name: str) -> tuple:
    """(lower, upper) [paper unit] the fit keeps ``name`` within: PARAMETERS' range
    intersected with :data:`PLAUSIBLE_BOUNDS`; open ends moved inside by 1e-9 of the span."""
    spec = PARAMETERS.get(name)
    if spec is None:
        raise CalibrationError(f"unknown parameter {name!r}")
    if spec.type != "double":
        raise CalibrationError(f"parameter {name} is a choice ({spec.range_text()}), "
                               f"not a number that can be fitted")
    lo = -1e12 if spec.min_value is None else spec.min_value
    hi = 1e12 if spec.max_value is None else spec.max_value
    if name in PLAUSIBLE_BOUNDS:
        plo, phi = PLAUSIBLE_BOUNDS[name]
        lo, hi = max(lo, plo), min(hi, phi)
    span = hi - lo
    if spec.min_value is not None and lo == spec.min_value and not spec.min_inclusive:
        lo += 1e-9 * span
    if spec.max_value is not None and hi == spec.max_value and not spec.max_inclusive:
        hi -= 1e-9 * span
    return float(lo), float(hi)


def _arrays(points):
    """slip, data, se, n arrays from CalibrationPoint / PassResult objects, replay's point
    dicts, or a mapping of arrays (slip, measured_net_traction_n, standard_error_n[, n])."""
    if isinstance(points, Mapping):
        slip = np.asarray(points["slip"], float)
        data = np.asarray(points["measured_net_traction_n"], float)
        se = np.asarray(points["standard_error_n"], float)
        n = np.broadcast_to(np.asarray(points.get("n", 9)), slip.shape).astype(float)
    else:
        rows = []
        for p in points:
            if isinstance(p, Mapping):
                rows.append((p["slip"], p.get("measured_net_traction_n"),
                             p.get("standard_error_n"), p.get("n", 9)))
            else:
                rows.append((p.slip, p.measured_net_traction_n, p.standard_error_n,
                             getattr(p, "n", 9)))
        if not rows:
            raise CalibrationError("no points to fit")
        slip, data, se, n = (np.array(c, dtype=float) for c in zip(*rows))
    if slip.size == 0:
        raise CalibrationError("no points to fit")
    if not (np.all(np.isfinite(slip)) and np.all(np.isfinite(data))):
        raise CalibrationError("points must have finite slip and force")
    if not np.all(np.isfinite(se) & (se > 0)):
        raise CalibrationError("every point needs a positive, finite standard error "
                               "(the residuals are weighted by it)")
    return slip, data, se, n


def _metrics(pred, data, se, n) -> Dict[str, float]:
    """The six measures of the net traction, MAD and RMSD in N (``mad_n``, ``rmsd_n``)."""
    g = goodness_of_fit(pred, data, se, n).as_json("n")
    return {k: g[k] for k in ("r2", "pw95ci_percent", "mad_n", "rmsd_n", "msad", "rmssd")}


class Predictor:
    """What a calibration fits: a parameter set -> the predicted net traction [N] at slips.

    The default predicts one wheel with the model ``kind`` (any of
    :data:`tire_traction.model.MODEL_KINDS`).  Its model is solved once and re-parametrised
    with ``with_parameters`` (no new contact solve for c, phi, K, CI or the load).  Other
    predictors (the tractor of :mod:`tire_traction.model.vehicle`) provide the same two
    methods.
    """

    def __init__(self, params: Mapping[str, Any], kind: str):
        if kind not in MODEL_KINDS:
            raise CalibrationError(f"unknown model {kind!r}: choose from "
                                   f"{', '.join(MODEL_KINDS)}")
        self.kind = kind
        self._model = build_model(params, kind)

    def __call__(self, params: Mapping[str, Any], slip) -> np.ndarray:
        """Net traction [N] at ``slip`` for the validated paper-unit ``params``."""
        return np.asarray(self.model_at(params).net_traction(slip), dtype=float)

    def model_at(self, params: Mapping[str, Any]):
        """The model for the validated paper-unit ``params`` (``efficiency(s)``,
        ``net_traction(s)``, ``predict_one(s)``): what the slip advice optimises."""
        return self._model.with_parameters(to_si(params))


class TractorPredictor:
    """The tractor (``vehicle.kind: tractor``, docs/tractor.md) as a calibration predictor:
    a parameter set -> the predicted drawbar pull P [N] at rear slips (fixed point of the
    weight transfer, front slip from the lead), the wheel model ``kind`` on both axles.

    The soil parameters are shared by the axles; each axle keeps its own tyre
    (``vehicle_params``, fixed during the fit).  The load tables are built lazily (only the
    nodes the fixed point reaches are solved).
    """

    def __init__(self, params: Mapping[str, Any], vehicle_params: Mapping[str, Any],
                 kind: str):
        from ..config import build_tractor, validate_vehicle
        if kind not in MODEL_KINDS:
            raise CalibrationError(f"unknown model {kind!r}: choose from "
                                   f"{', '.join(MODEL_KINDS)}")
        self.kind = kind
        self.vehicle_params = validate_vehicle(vehicle_params)
        self._model = build_tractor(params, self.vehicle_params, kind, lazy=True)

    def __call__(self, params: Mapping[str, Any], slip) -> np.ndarray:
        """Drawbar pull [N] at rear slip ``slip`` for the validated paper-unit ``params``."""
        return np.asarray(self.model_at(params).net_traction(slip), dtype=float)

    def model_at(self, params: Mapping[str, Any]):
        """The tractor for the validated paper-unit ``params`` (``net_traction(s)`` = P,
        ``efficiency(s)`` = TE, ``predict_one(s)``)."""
        from ..config import to_vehicle
        _, fsi, rsi = to_vehicle(params, self.vehicle_params)
        return self._model.with_parameters(fsi, rsi)


class FitProblem:
    """Weighted residuals of one predictor as a function of the parameters: ``(F(s_i;
    theta) - d_i) / u_i``, a large penalty where the model has no solution (shared by
    :func:`calibrate` and the online identifier)."""

    def __init__(self, params, model, names, slip, data, se, predictor=None):
        self.base = validate(params)
        self.model = model
        self.predictor = predictor if predictor is not None else Predictor(self.base, model)
        self.names = tuple(names)
        self.slip, self.data, self.se = slip, data, se
        self.nfev = 0

    def params_at(self, theta) -> dict:
        p = dict(self.base)
        for name, v in zip(self.names, theta):
            p[name] = float(v)
        return p

    def predict(self, theta, slip=None):
        p = validate(self.params_at(theta))
        self.nfev += 1
        return self.predictor(p, self.slip if slip is None else slip)

    def residuals(self, theta, idx=None):
        try:
            pred = self.predict(theta)
        except (ModelError, ParameterError, FloatingPointError, ZeroDivisionError):
            pred = None
        if pred is None or not np.all(np.isfinite(pred)):
            r = np.full(self.slip.shape, _PENALTY)
        else:
            r = (pred - self.data) / self.se
        return r if idx is None else r[idx]


def fit_least_squares(problem, x0, lo, hi, scale, idx=None):
    """The bounded weighted least-squares fit of calibrate (and of the online identifier's
    fallback): scipy's ``least_squares`` (trust-region reflective) on
    ``problem.residuals(theta, idx)`` in the scaled variables x = theta / scale, from
    ``x0``, within [``lo``, ``hi``] (paper units, arrays like ``scale``).  ``idx``: the points
    kept (leave-one-pass-out), None = all.  Returns scipy's ``OptimizeResult`` (``x`` scaled:
    theta = ``x * scale``)."""
    def fun(x):
        return problem.residuals(x * scale, idx)
    res = optimize.least_squares(fun, x0 / scale, bounds=(lo / scale, hi / scale),
                                 method="trf", diff_step=1e-6, x_scale=1.0,
                                 xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=400)
    return res


def _jacobian(problem, theta, lo, hi, scale):
    """Central-difference Jacobian of the weighted residuals w.r.t. theta [1/paper unit]
    (one-sided next to a bound)."""
    r0 = problem.residuals(theta)
    J = np.zeros((r0.size, theta.size))
    for j in range(theta.size):
        h = _REL_STEP * scale[j]
        up, dn = theta.copy(), theta.copy()
        up[j] = min(theta[j] + h, hi[j])
        dn[j] = max(theta[j] - h, lo[j])
        if up[j] == dn[j]:
            continue
        J[:, j] = (problem.residuals(up) - problem.residuals(dn)) / (up[j] - dn[j])
    return J, r0


@dataclass
class FitAssessment:
    """What :func:`assess_fit` finds at an optimum (paper units, ``names`` order)."""

    parameters: Dict[str, FittedParameter]
    jacobian: np.ndarray                    #: d(weighted residual)/d(theta), points x parameters
    residuals: np.ndarray                   #: weighted residuals (pred - data) / SE [-]
    chi2: float
    dof: int
    s2: float                               #: chi^2 / dof (NaN for dof <= 0)
    t_quantile: float
    covariance: Optional[np.ndarray]
    correlation: Optional[np.ndarray]
    ill_posed: bool
    warnings: List[str]


def assess_fit(problem, names: Sequence[str], theta, theta_init, lo, hi, scale, *,
               model: str, confidence: float = 0.95) -> "FitAssessment":
    """Uncertainty and identifiability at a least-squares optimum (the part of
    :func:`calibrate` after the fit, shared with the online identifier of
    :mod:`tire_traction.analysis.identification`).

    problem: anything with ``residuals(theta)`` -> weighted residuals (pred - data) / SE;
    names: the fitted parameters; theta: the optimum, theta_init: the starting values, lo /
    hi: the bounds, scale: the variable scaling [paper units, arrays in ``names`` order];
    model: named in the warnings.  Runs the checks of the module docstring (no dof, no
    influence, collinear, at bound, interval spanning the range) and returns a
    :class:`FitAssessment`; never raises for an ill-posed problem.
    """
    warnings: List[str] = []
    ill = False
    J, r = _jacobian(problem, theta, lo, hi, scale)
    m, p = r.size, len(names)
    chi2 = float(r @ r)
    dof = m - p
    s2 = chi2 / dof if dof > 0 else math.nan
    tq = float(stats.t.ppf(0.5 + confidence / 2, dof)) if dof > 0 else math.nan
    if m < p + 1:
        ill = True
        warnings.append(f"ill-posed: {m} pass(es) for {p} parameter(s): at least {p + 1} are "
                        f"needed for a confidence interval (degrees of freedom m - p = {dof})")

    # influence and collinearity on the Jacobian per 100 % change of each parameter
    Js = J * scale
    norms = np.linalg.norm(Js, axis=0)
    determined = np.ones(p, dtype=bool)
    for j in range(p):
        if norms[j] <= _NO_INFLUENCE or norms[j] <= 1e-9 * float(norms.max()):
            determined[j] = False
            ill = True
            warnings.append(f"ill-posed: {names[j]} has no influence on the predicted net "
                            f"traction of the {model} model (Jacobian column "
                            f"{norms[j]:.2g} SE per 100 % change): it cannot be fitted")
    live = np.flatnonzero(determined)
    if live.size >= 2:
        Jn = Js[:, live] / norms[live]
        _, sv, vt = np.linalg.svd(Jn, full_matrices=False)
        if sv[-1] <= _COLLINEAR * sv[0]:
            v = vt[-1]
            involved = [names[live[k]] for k in np.flatnonzero(np.abs(v) > 0.2)]
            for k in np.flatnonzero(np.abs(v) > 0.2):
                determined[live[k]] = False
            ill = True
            warnings.append(f"ill-posed: {', '.join(involved)} are collinear in the {model} "
                            f"model (normalised Jacobian singular, condition "
                            f"{sv[0] / max(sv[-1], 1e-300):.2g}): the run determines one "
                            f"combination of them, not each")

    cov = corr = None
    stderr = np.full(p, math.nan)
    if dof > 0 and J.size:
        JtJ = J.T @ J
        try:
            if not determined.all():
                raise np.linalg.LinAlgError
            cov = np.linalg.inv(JtJ) * s2
        except np.linalg.LinAlgError:
            cov = np.linalg.pinv(JtJ) * s2
        d = np.sqrt(np.clip(np.diag(cov), 0, None))
        stderr = np.where(determined, d, math.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(d, d)
        for a in range(p):
            for b in range(a + 1, p):
                if determined[a] and determined[b] and abs(corr[a, b]) > 0.99:
                    warnings.append(f"{names[a]} and {names[b]} are strongly correlated "
                                    f"(r = {corr[a, b]:+.3f}): their intervals are wide and "
                                    f"move together")

    fitted: Dict[str, FittedParameter] = {}
    for j, nm in enumerate(names):
        half = tq * stderr[j]
        fp = FittedParameter(nm, float(theta_init[j]), float(theta[j]), float(stderr[j]),
                             float(theta[j] - half), float(theta[j] + half),
                             float(lo[j]), float(hi[j]), determined=bool(determined[j]))
        tol = _BOUND_TOL * (hi[j] - lo[j]) + 1e-12
        if determined[j] and (theta[j] - lo[j] <= tol or hi[j] - theta[j] <= tol):
            fp.at_bound = True
            ill = True
            which = "lower" if theta[j] - lo[j] <= tol else "upper"
            warnings.append(f"ill-posed: {nm} = {theta[j]:g} is at its {which} bound "
                            f"({lo[j]:g} .. {hi[j]:g}): the run wants a value outside the "
                            f"plausible range; its interval is not meaningful")
        if determined[j] and math.isfinite(half) and fp.ci_low <= lo[j] and fp.ci_high >= hi[j]:
            ill = True
            warnings.append(f"ill-posed: the {confidence * 100:g} % interval of {nm} "
                            f"({fp.ci_low:g} .. {fp.ci_high:g}) spans its whole allowed range "
                            f"({lo[j]:g} .. {hi[j]:g}): the run does not determine it")
        fitted[nm] = fp
    return FitAssessment(fitted, J, r, chi2, dof, s2, tq, cov, corr, ill, warnings)


# ----------------------------------------------------------------------------- calibrate
def calibrate(points, params: Mapping[str, Any] | None = None, model: str = "elliptic",
              fit_names: Sequence[str] | None = None, *, cross_validate: bool = True,
              confidence: float = 0.95, predictor=None) -> CalibrationResult:
    """Least-squares fit of ``fit_names`` to ``points`` for one model kind.

    points: :class:`CalibrationPoint` / segmentation ``PassResult`` objects (or replay's
    point dicts, or a mapping of arrays) -- slip [-], mean net traction [N], SE [N], n_i.
    params: the starting parameter set (paper units; defaults filled in, validated).
    model: 'constant', 'elliptic', 'brixius' or 'wismer_luth'.
    fit_names: parameter names (default :data:`DEFAULT_FIT` [model]).

    Never raises for an ill-posed problem: see ``result.ill_posed`` and ``result.warnings``.
    Raises :class:`CalibrationError` for bad input and ParameterError / ModelError when the
    starting parameters are invalid or have no solution.
    """
    slip, data, se, n = _arrays(points)
    params = dict(defaults() if params is None else params)
    names = tuple(DEFAULT_FIT.get(model, ()) if fit_names is None else fit_names)
    if not names:
        raise CalibrationError("nothing to fit: give at least one parameter")
    if len(set(names)) != len(names):
        raise CalibrationError(f"parameter listed twice in {', '.join(names)}")
    bounds = [parameter_bounds(nm) for nm in names]
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    problem = FitProblem(params, model, names, slip, data, se, predictor)
    theta_init = np.array([float(problem.base[nm]) for nm in names])
    margin = 1e-3 * (hi - lo)
    theta0 = np.clip(theta_init, lo + margin, hi - margin)
    scale = np.where(np.abs(theta0) > 0, np.abs(theta0), hi - lo)
    warnings: List[str] = []
    ill = False
    m, p = slip.size, len(names)

    pred_before = problem.predict(theta_init)    # raises if the starting set is unusable
    for nm, a, b in zip(names, theta_init, theta0):
        if a != b:
            warnings.append(f"{nm}: starting value {a:g} is outside the plausible range "
                            f"[{lo[names.index(nm)]:g}, {hi[names.index(nm)]:g}]; "
                            f"started from {b:g}")

    res = fit_least_squares(problem, theta0, lo, hi, scale)
    theta = np.clip(res.x * scale, lo, hi)
    if not res.success:
        warnings.append(f"least squares did not converge: {res.message}")
        ill = True

    fa = assess_fit(problem, names, theta, theta_init, lo, hi, scale, model=model,
                    confidence=confidence)
    warnings += fa.warnings
    ill = ill or fa.ill_posed
    chi2, dof, s2, tq = fa.chi2, fa.dof, fa.s2, fa.t_quantile
    cov, corr, fitted = fa.covariance, fa.correlation, fa.parameters

    pred_after = problem.predict(theta)
    before = _metrics(pred_before, data, se, n)
    after = _metrics(pred_after, data, se, n)

    pred_cv = cv = None
    if cross_validate:
        if m - 1 < p or m < 3:
            warnings.append(f"no leave-one-pass-out cross-validation: {m} pass(es), "
                            f"{p} parameter(s)")
        else:
            pred_cv = np.empty(m)
            x_full = theta / scale
            for i in range(m):
                keep = np.flatnonzero(np.arange(m) != i)
                ri = fit_least_squares(problem, x_full * scale, lo, hi, scale, idx=keep)
                th_i = np.clip(ri.x * scale, lo, hi)
                pred_cv[i] = problem.predict(th_i, slip=slip[i:i + 1])[0]
            cv = _metrics(pred_cv, data, se, n)

    final = validate(problem.params_at(theta))
    return CalibrationResult(
        model=model, fit_names=names, parameters=fitted, params=final,
        initial_params=problem.base, slip=slip, data=data, se=se, n=n,
        predicted_before=pred_before, predicted_after=pred_after, predicted_cv=pred_cv,
        before=before, after=after, cross_validated=cv, chi2=chi2, dof=dof, s2=s2,
        t_quantile=tq, covariance=cov, correlation=corr, ill_posed=ill, warnings=warnings,
        success=bool(res.success), message=str(res.message), nfev=problem.nfev)


# ----------------------------------------------------------------------------- reporting
def _g(x, fmt=".4g"):
    return "—" if x is None or not math.isfinite(x) else format(x, fmt)


def format_result(res: CalibrationResult) -> str:
    lines = []
    conf = "95 %"
    lines.append(f"Calibration of the {res.model} model on {res.slip.size} pass(es): "
                 f"{len(res.fit_names)} parameter(s), chi² = {res.chi2:.3f}, dof = {res.dof}, "
                 f"s² = chi²/dof = {_g(res.s2, '.3f')}, t(0.975, {res.dof}) = "
                 f"{_g(res.t_quantile, '.3f')}")
    lines.append("")
    lines.append(f"{'parameter':<26}{'unit':>9}{'initial':>11}{'fitted':>12}{'std.err':>11}"
                 f"   {conf + ' interval':<25}{'bounds':<20}")
    for fp in res.parameters.values():
        if not fp.determined:
            ci = "undetermined"
        elif not math.isfinite(fp.stderr):
            ci = "— (no dof)"
        else:
            ci = f"[{fp.ci_low:.4g}, {fp.ci_high:.4g}]"
        flag = "  AT BOUND" if fp.at_bound else ""
        lines.append(f"{fp.name:<26}{fp.unit:>9}{fp.initial:>11.4g}{fp.value:>12.5g}"
                     f"{_g(fp.stderr):>11}   {ci:<25}[{fp.lower_bound:g}, {fp.upper_bound:g}]"
                     f"{flag}")
    if res.correlation is not None and len(res.fit_names) > 1:
        pairs = [f"{a} / {b}: {res.correlation[i, j]:+.3f}"
                 for i, a in enumerate(res.fit_names) for j, b in enumerate(res.fit_names)
                 if j > i and np.isfinite(res.correlation[i, j])]
        if pairs:
            lines.append("correlation: " + "; ".join(pairs))
    lines.append("")
    lines.append("Goodness of fit, net traction (Schunn & Wallach; layout of table 5)")
    cols = [("before", res.before), ("fitted", res.after)]
    if res.cross_validated is not None:
        cols.append(("leave-one-out", res.cross_validated))
    lines.append(f"{'':12}" + "".join(f"{c:>16}" for c, _ in cols))
    for label, key, fmt, div in [("r²", "r2", ".3f", 1), ("Pw95CI %", "pw95ci_percent", ".1f", 1),
                                 ("MAD kN", "mad_n", ".3f", 1e3), ("RMSD kN", "rmsd_n", ".3f", 1e3),
                                 ("MSAD", "msad", ".3f", 1), ("RMSSD", "rmssd", ".3f", 1)]:
        lines.append(f"{label:12}" + "".join(f"{_g(m[key] / div, fmt):>16}" for _, m in cols))
    lines.append("")
    lines.append(f"{'pass':>4} {'slip %':>7} {'meas. kN':>9} {'SE kN':>7} {'before':>8} "
                 f"{'fitted':>8}" + (f" {'LOO':>8}" if res.predicted_cv is not None else ""))
    for i in range(res.slip.size):
        row = (f"{i + 1:>4} {res.slip[i] * 100:7.2f} {res.data[i] / 1e3:9.4f} "
               f"{res.se[i] / 1e3:7.4f} {res.predicted_before[i] / 1e3:8.4f} "
               f"{res.predicted_after[i] / 1e3:8.4f}")
        if res.predicted_cv is not None:
            row += f" {res.predicted_cv[i] / 1e3:8.4f}"
        lines.append(row)
    lines.append("")
    if res.ill_posed:
        lines.append("ILL-POSED: the fitted values are not confident numbers (see the warnings)")
    else:
        lines.append("well-posed: every parameter determined, inside its bounds")
    return "\n".join(lines)


def _yaml_float(v: float) -> str:
    s = repr(float(v))
    if "e" in s or "E" in s:
        mant, exp = s.lower().split("e")
        if "." not in mant:
            mant += ".0"
        if exp[0] not in "+-":
            exp = "+" + exp
        return f"{mant}e{exp}"
    return s if "." in s else s + ".0"


def write_params_yaml(path, res: CalibrationResult, header_lines: Sequence[str] = ()) -> None:
    """Write the full fitted parameter set as ROS 2 params YAML (``/**: ros__parameters:``,
    nested keys, every float with a decimal point so ROS types it as double).  ``model.kind``
    names the calibrated model (``semi_empirical`` with ``model.deformation`` for the
    paper's model)."""
    p = dict(res.params)
    if res.model in ("constant", "elliptic"):
        p["model.kind"] = "semi_empirical"
        p["model.deformation"] = res.model
    else:
        p["model.kind"] = res.model
    tree: Dict[str, Dict[str, Any]] = {}
    for name in PARAMETERS:
        group, key = name.split(".", 1)
        tree.setdefault(group, {})[key] = p[name]
    out = [f"# {h}" if h else "#" for h in header_lines]
    out += ["/**:", "  ros__parameters:"]
    for group, items in tree.items():
        out.append(f"    {group}:")
        for key, value in items.items():
            spec = PARAMETERS[f"{group}.{key}"]
            text = _yaml_float(value) if spec.type == "double" else str(value)
            note = ""
            if f"{group}.{key}" in res.parameters:
                fp = res.parameters[f"{group}.{key}"]
                note = (f"   # fitted, {spec.unit}; 95 % CI [{fp.ci_low:.4g}, {fp.ci_high:.4g}]"
                        if fp.determined and math.isfinite(fp.stderr)
                        else f"   # fitted, {spec.unit}; UNDETERMINED")
            out.append(f"      {key}: {text}{note}")
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


# ----------------------------------------------------------------------------- bag input
def read_points(bag, config=None, wheel_topic="/wheel_speed", ground_topic="/ground_speed",
                force_topic="/drawbar_force", joint=None):
    """A bag's experimental points, read and segmented as ``tire-traction replay`` does
    (:func:`tire_traction.analysis.runs.stream_run`: flat memory, however long the bag).

    ``joint``: the JointState joint(s) of the driven wheel(s), a name, a comma-separated
    string or a sequence of names (None: every joint, as :class:`RunTopics`).

    Returns (points, segmentation result, run info).  Raises the reader's BagError or
    SegmentationError.
    """
    cfg = (config or SegmentationConfig()).validate()
    topics = RunTopics.make(wheel_topic, ground_topic, force_topic, joint)
    segmenter, info = stream_run(bag, topics, config=cfg, progress=False)
    seg = segmenter.finish()
    return segmentation_points(seg), seg, info


def segmentation_points(seg) -> List[CalibrationPoint]:
    """The points of a segmented run (slip [-], mean net traction [N], SE [N], n_i)."""
    return [CalibrationPoint(p.slip, p.measured_net_traction_n, p.standard_error_n, p.n)
            for p in seg.points]
