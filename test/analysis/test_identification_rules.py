"""OnlineIdentifier's documented rules at their boundaries, through its public interface:
the batching of :meth:`poll` (``process_every`` samples, ``process_period_s`` and
``idle_flush_s`` of the caller's clock, each at exactly its value), passes without a
positive standard error left out of the fit, and a predictor that refuses the slope
probes of the slip-error weights (the fit without them)."""
import numpy as np
import pytest

from helpers.runs import run_arrays
from tire_traction.analysis.identification import OnlineIdentifier
from tire_traction.analysis.segmentation import FORCE, GROUND, WHEEL
from tire_traction.config import build_model, defaults, validate
from tire_traction.errors import ParameterError

PASSES = [(40.0, 3000.0, 0.08, 1.5), (40.0, 4500.0, 0.16, 1.5), (40.0, 5500.0, 0.26, 1.5)]


def _feed(ident, a):
    """run_arrays' samples into ``ident`` (one extend: processed at once)."""
    codes = np.concatenate([np.full(a['force_t'].size, FORCE), np.full(a['ground_t'].size,
                            GROUND), np.full(a['wheel_t'].size, WHEEL)])
    stamps = np.concatenate([a['force_t'], a['ground_t'], a['wheel_t']])
    values = np.concatenate([a['force_n'], a['ground_m_s'], a['wheel_rad_s']])
    order = np.argsort(stamps, kind='stable')
    return ident.extend(codes[order], stamps[order], values[order])


def test_poll_processes_at_exactly_process_every_and_process_period_s():
    ident = OnlineIdentifier(defaults(), process_every=3, process_period_s=60.0)
    ident.force(1, 1000.0)
    ident.force(2, 1000.0)
    assert ident.poll(None) is False and ident.buffered == 2    # 2 < process_every
    ident.force(3, 1000.0)
    ident.poll(None)
    assert ident.buffered == 0 and ident.count(FORCE) == 3     # exactly process_every
    ident = OnlineIdentifier(defaults(), process_every=10**6, process_period_s=60.0)
    ident.force(1, 1000.0)
    ident.poll(100.0)                                           # the clock starts here
    ident.force(2, 1000.0)
    ident.poll(159.999)
    assert ident.buffered == 2 and ident.count(FORCE) == 0
    ident.force(3, 1000.0)
    ident.poll(160.0)                                           # exactly 60 s later
    assert ident.buffered == 0 and ident.count(FORCE) == 3


def test_poll_closes_the_open_pass_after_exactly_idle_flush_s_without_a_sample():
    a = run_arrays(PASSES[:1], turn_s=1.0)        # the pass ends 1 s before the samples do
    ident = OnlineIdentifier(defaults(), process_every=10**6, idle_flush_s=25.0)
    _feed(ident, a)
    assert ident.passes_seen == 0                 # still open: nothing after it settled it
    ident.poll(500.0)
    ident.poll(524.999)
    assert ident.passes_seen == 0
    ident.poll(525.0)
    assert ident.passes_seen == 1 and ident.estimate.passes_in_window == 1


def test_passes_without_a_positive_standard_error_are_not_fitted():
    """A noise-free draft gives nine equal window means: SE 0, a weight of 1 / 0; such a
    pass is found (``passes_seen``) but not used; the same passes with noise are."""
    for noise, used in ((0.0, 0), (50.0, 3)):
        ident = OnlineIdentifier(defaults())
        _feed(ident, run_arrays(PASSES, force_noise=noise))
        ident.finish()
        assert ident.passes_seen == 3
        assert ident.estimate.passes_in_window == used, noise
        assert len(ident.history) == used


class _Refusing:
    """The default model's net traction [N] at the slips it was made for; ParameterError
    at any other slip (the slope probes at slip +- 1e-4 of the slip-error weights)."""

    def __init__(self, slips):
        self.slips = set(np.round(np.asarray(slips, dtype=float), 12).tolist())
        self.calls = self.refused = 0

    def __call__(self, params, slip):
        self.calls += 1
        s = np.atleast_1d(np.asarray(slip, dtype=float))
        if not set(np.round(s, 12).tolist()) <= self.slips:
            self.refused += 1
            raise ParameterError('no slope here', 'slip')
        m = build_model(validate(params))
        return np.array([m.predict_one(x)[0] for x in s])


def test_a_predictor_refusing_the_slope_probes_gives_the_fit_without_slip_errors():
    slips = np.array([0.05, 0.1, 0.15, 0.2, 0.3])
    m = build_model(validate({**defaults(), 'soil.cohesion_kpa': 20.0,
                              'soil.shear_modulus_m': 0.04}))
    force = np.array([m.predict_one(s)[0] for s in slips]) + np.array([40, -30, 20, -10, 30.])
    se = np.full(5, 80.0)
    slip_se = np.full(5, 0.004)
    pred = _Refusing(slips)
    with_errors = OnlineIdentifier(defaults(), {'identify.slip_errors': True},
                                   predictor=pred).fit_points(slips, force, se, slip_se)
    assert pred.refused > 0
    plain = OnlineIdentifier(defaults(), {'identify.slip_errors': False},
                             predictor=_Refusing(slips)).fit_points(slips, force, se, slip_se)
    assert with_errors.determined and plain.determined
    for name, v in plain.values().items():
        assert with_errors.values()[name] == pytest.approx(v, rel=1e-6), name


def test_when_minpack_reports_a_failure_the_trf_fit_finds_the_same_optimum(monkeypatch):
    """MINPACK's Levenberg-Marquardt reporting a failure (ier 5: too many evaluations,
    simulated) hands the fit to calibrate's trust-region fit, whose result is the weighted
    least-squares optimum: the one scipy's least_squares finds on the residuals written out
    here, (F(theta, s_i) - F_i) / SE_i (slip_errors off, no shrinkage), within the bounds."""
    from scipy import optimize

    from tire_traction.analysis import identification
    from tire_traction.analysis.calibration import parameter_bounds
    slips = np.array([0.05, 0.1, 0.15, 0.2, 0.3])
    truth = validate({**defaults(), 'soil.cohesion_kpa': 20.0, 'soil.shear_modulus_m': 0.04})
    m = build_model(truth)
    force = np.array([m.predict_one(s)[0] for s in slips]) + np.array([40, -30, 20, -10, 30.])
    se = np.array([80.0, 60.0, 90.0, 70.0, 100.0])
    settings = {'identify.slip_errors': False, 'identify.se_shrinkage': 0.0}
    names = ('soil.cohesion_kpa', 'soil.shear_modulus_m')

    def residuals(theta):
        p = validate({**defaults(), **dict(zip(names, theta))})
        model = build_model(p)
        return (np.array([model.predict_one(s)[0] for s in slips]) - force) / se
    lo, hi = zip(*(parameter_bounds(n) for n in names))
    want = optimize.least_squares(residuals, [25.0, 0.05], bounds=(lo, hi), x_scale=[25, 0.05],
                                  xtol=1e-12, ftol=1e-12, gtol=1e-12).x
    calls = []

    def failing(fun, x0, **kw):
        calls.append(1)
        return x0, None, {}, 'simulated: maxfev reached', 5
    monkeypatch.setattr(identification.optimize, 'leastsq', failing)
    est = OnlineIdentifier(defaults(), settings).fit_points(slips, force, se)
    assert calls and est.determined
    got = est.values()
    for n, w in zip(names, want):
        assert got[n] == pytest.approx(w, rel=1e-4), n
    monkeypatch.undo()
    lm = OnlineIdentifier(defaults(), settings).fit_points(slips, force, se).values()
    for n, w in zip(names, want):                        # MINPACK itself: the same optimum
        assert lm[n] == pytest.approx(w, rel=1e-4), n
