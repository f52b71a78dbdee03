"""Fuzz (hypothesis) of the slip and model functions over the whole float range (issue 6).

* ``slip_ratio`` / ``slip_ratio_array``: any floats (NaN, +-inf, subnormals, huge, -0.0) for
  wheel speed, ground speed and rolling radius -> ``(s, OK)`` with 0 <= s <= 1, or
  ``(NaN, non-OK status)``; never an exception, never a warning.
* the model: ``TractionModel(to_si(params))`` (and :func:`build_model` for every
  ``model.kind``) over parameter sets drawn from each parameter's declared range
  (``config.PARAMETERS``: min/max with their inclusive flags, choices) -> either the
  project's own error (:class:`ParameterError` from ``validate``, :class:`ModelError` from the
  solve) or a model whose ``net_traction``/``efficiency``/``gross_traction``/
  ``rolling_resistance`` over any slip are finite numbers.  Slip outside 0..1 and +-inf are
  clipped to 0..1 (documented in ``TractionModel``: slip 0..1); NaN slip is the one input
  that gives NaN net traction (NaN in -> NaN out, see docs/faults.md), never a NaN for a
  non-NaN slip.

Every example runs with numpy floating-point errors raised (``np.errstate(all='raise')``
would be too strict for intentional ``errstate`` blocks, so RuntimeWarnings are turned into
errors instead) and a 2 s deadline per example.
"""
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tire_traction import config as P
from tire_traction.analysis.slip import SlipStatus, slip_ratio, slip_ratio_array
from tire_traction.errors import ModelError
from tire_traction.model import TractionModel

FUZZ = settings(deadline=2000, max_examples=100, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
MODEL_FUZZ = settings(deadline=2000, max_examples=100, derandomize=True, database=None,
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
special_floats = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308,
                                  1e-300, 1.7976931348623157e308, -1.7976931348623157e308,
                                  math.inf, -math.inf, math.nan, 0.05, 0.0499999, 1.0, -1.0])
floats = st.one_of(any_float, special_floats)


def _check_slip(s, status):
    assert isinstance(status, SlipStatus)
    assert isinstance(s, float)
    if status is SlipStatus.OK:
        assert 0.0 <= s <= 1.0, (s, status)
    else:
        assert math.isnan(s), (s, status)


@FUZZ
@given(w=floats, v=floats, r=floats, linear=st.booleans())
def test_slip_ratio_whole_float_range(w, v, r, linear):
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        s, status = slip_ratio(w, v, r, wheel_is_linear=linear)
    _check_slip(s, status)
    if not (math.isfinite(w) and math.isfinite(v)):
        assert status is SlipStatus.INVALID


@FUZZ
@given(ws=st.lists(floats, min_size=0, max_size=12), v=floats, r=floats,
       linear=st.booleans())
def test_slip_ratio_array_whole_float_range_and_equals_scalar(ws, v, r, linear):
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        s, status = slip_ratio_array(np.array(ws, dtype=float), v, r, wheel_is_linear=linear)
    assert s.shape == status.shape == (len(ws),)
    for w, si, sti in zip(ws, s, status):
        ref, ref_status = slip_ratio(w, v, r, wheel_is_linear=linear)
        assert int(sti) == int(ref_status), (w, v, r, sti, ref_status)
        if ref_status is SlipStatus.OK:
            assert 0.0 <= si <= 1.0 and si == pytest.approx(ref, rel=1e-12, abs=1e-15)
        else:
            assert math.isnan(si)


@pytest.mark.parametrize('x', [None, 'abc', '', object(), [1.0], {}])
def test_slip_ratio_non_numbers_are_invalid(x):
    s, status = slip_ratio(x, 1.0, 0.79)
    assert status is SlipStatus.INVALID and math.isnan(s)


# ------------------------------------------------------------------------ the model
def _value_strategy(spec: P.ParamSpec):
    if spec.choices:
        return st.sampled_from(spec.choices)
    lo, hi = spec.min_value, spec.max_value
    base = st.floats(min_value=lo, max_value=hi, exclude_min=not spec.min_inclusive,
                     exclude_max=not spec.max_inclusive, allow_nan=False,
                     allow_subnormal=lo is not None and lo < 2.2250738585072014e-308)
    # the edges (tiny and huge) and the default's neighbourhood are where things break
    edges = [x for x in (lo, hi, spec.default) if x is not None]
    near = [math.nextafter(lo, math.inf)] if lo is not None else []
    near += [math.nextafter(hi, -math.inf)] if hi is not None else []
    picks = [x for x in edges
             if (x != lo or spec.min_inclusive) and (x != hi or spec.max_inclusive)]
    picks += near
    return st.one_of(base, st.sampled_from(picks),
                     st.floats(min_value=0.5, max_value=2.0).map(lambda f: spec.default * f)
                     .filter(lambda x: (lo is None or x > lo or (spec.min_inclusive and x == lo))
                             and (hi is None or x < hi or (spec.max_inclusive and x == hi))))


@st.composite
def parameter_sets(draw, vary=None):
    """A full parameter set: a random subset of parameters drawn from its range, the rest
    at the default (so that many sets are solvable), or every parameter random."""
    p = P.defaults()
    names = list(P.PARAMETERS)
    if draw(st.booleans()):
        chosen = names
    else:
        chosen = draw(st.lists(st.sampled_from(names), min_size=1, max_size=4, unique=True))
    for name in chosen:
        p[name] = draw(_value_strategy(P.PARAMETERS[name]))
    return p


slips = st.one_of(st.floats(allow_nan=False, allow_infinity=True, allow_subnormal=True),
                  st.floats(min_value=0.0, max_value=1.0),
                  st.sampled_from([0.0, -0.0, 1.0, 5e-324, 1e-300, -1.0, 2.0, math.inf,
                                   -math.inf, 1.7976931348623157e308]))


def _solve(p, kind=None):
    """validate + solve; the project's own errors are fine (return None)."""
    try:
        p = P.validate(p)
        if kind is None:
            return TractionModel(P.to_si(p))
        return P.build_model(p, kind)
    except (P.ParameterError, ModelError):
        return None


def _check_model(m, ss):
    arr = np.array(ss, dtype=float)
    for fn in (m.net_traction, m.efficiency, m.gross_traction, m.rolling_resistance):
        out = np.asarray(fn(arr), dtype=float)
        assert out.shape == arr.shape
        assert np.all(np.isfinite(out)), (fn.__name__, ss, out)
        for s, o in zip(ss, out):
            scalar = fn(s)
            assert isinstance(scalar, float) and math.isfinite(scalar), (fn.__name__, s, scalar)
            assert scalar == pytest.approx(float(o), rel=1e-9, abs=1e-9)
    eff = np.asarray(m.efficiency(arr))
    assert np.all((eff >= 0.0) & (eff <= 1.0)), (ss, eff)


# A draw without solution (the project's own error) checks nothing about the model: each
# fuzz test counts its draws and requires a minimum share that solved, so that a strategy
# (or a solver) that stops producing solvable sets fails instead of passing vacuously.
# With derandomize=True the counts are fixed; measured: 26-29 of 100 draws solve (half
# of the draws set every parameter at random, which rarely has a contact solution).
MIN_SOLVED_SHARE = 0.2


@MODEL_FUZZ
@given(p=parameter_sets(), ss=st.lists(slips, min_size=1, max_size=6))
def _fuzz_model(tally, p, ss):
    tally[0] += 1
    with warnings.catch_warnings():
        warnings.simplefilter('error')          # RuntimeWarning (overflow, 0/0) = failure
        m = _solve(p)
        if m is None:
            return
        tally[1] += 1
        _check_model(m, ss)


def test_model_over_parameter_ranges_and_any_slip():
    tally = [0, 0]                              # draws, draws that solved
    _fuzz_model(tally)
    assert tally[0] >= 50 and tally[1] >= MIN_SOLVED_SHARE * tally[0], tally


@MODEL_FUZZ
@given(p=parameter_sets(), ss=st.lists(slips, min_size=1, max_size=4))
def _fuzz_kind(kind, tally, p, ss):
    tally[0] += 1
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        m = _solve(p, kind)
        if m is None:
            return
        tally[1] += 1
        _check_model(m, ss)


@pytest.mark.parametrize('kind', P.PARAMETERS['model.kind'].choices)
def test_every_model_kind_over_parameter_ranges(kind):
    tally = [0, 0]
    _fuzz_kind(kind, tally)
    assert tally[0] >= 50 and tally[1] >= MIN_SOLVED_SHARE * tally[0], (kind, tally)


def test_wismer_luth_tiny_width_is_model_error_or_finite():
    p = P.defaults()
    p.update({'tyre.contact_width_m': 5e-324, 'model.bn_width': 'contact'})
    try:
        m = P.build_model(P.validate(p), 'wismer_luth')
    except ModelError:
        return
    assert math.isfinite(m.net_traction(0.0))


def test_wismer_luth_tiny_cone_index_at_full_load_is_model_error_or_finite():
    # Cn = 1e-303: 1.2 / Cn is finite, W (1.2 / Cn + 0.04) is not for W = 1000 kN
    p = P.defaults()
    p.update({'soil.cone_index_kpa': 1e-300, 'tyre.load_kn': 1000.0,
              'tyre.section_width_m': 1.0, 'tyre.outer_diameter_m': 1.0})
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        try:
            m = P.build_model(P.validate(p), 'wismer_luth')
        except ModelError:
            return
        _check_model(m, [0.0, 0.2, 1.0])


def test_nan_slip_rule():
    """NaN slip: net traction NaN (NaN in -> NaN out), never an exception; +-inf clipped."""
    m = TractionModel(P.to_si(P.validate(P.defaults())))
    assert math.isnan(m.net_traction(math.nan))
    out = m.net_traction(np.array([math.nan, 0.1]))
    assert math.isnan(out[0]) and math.isfinite(out[1])
    assert math.isnan(m.efficiency(math.nan))          # NaN in -> NaN out, both
    assert m.net_traction(math.inf) == m.net_traction(1.0)
    assert m.net_traction(-math.inf) == m.net_traction(0.0)
    assert m.net_traction(-0.5) == m.net_traction(0.0)
    assert m.net_traction(7.0) == m.net_traction(1.0)


@FUZZ
@given(p=parameter_sets())
def test_validate_raises_only_parameter_error(p):
    # any value of the right type inside the declared ranges: validate gives a set or a
    # ParameterError, nothing else
    try:
        P.validate(p)
    except P.ParameterError:
        pass


@FUZZ
@given(name=st.sampled_from([n for n, s in P.PARAMETERS.items() if not s.choices]),
       value=st.one_of(any_float, special_floats))
def test_validate_out_of_range_or_nonfinite_is_parameter_error(name, value):
    p = P.defaults()
    p[name] = value
    try:
        out = P.validate(p)
    except P.ParameterError as exc:
        # the message names the parameter that was set (as the one out of range, or as the
        # partner of a combination rule, e.g. deflection < section height), and ``exc.name``
        # is a parameter the message names
        assert name in str(exc), (name, value, str(exc))
        assert exc.name in P.PARAMETERS and exc.name in str(exc), (name, exc.name, str(exc))
        return
    assert math.isfinite(out[name])
