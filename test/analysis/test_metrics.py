"""Schunn–Wallach measures on hand-computed fixtures, cross-checked against numpy/scipy."""
import math

import numpy as np
import pytest
from scipy import stats

from tire_traction.analysis import metrics

# hand fixture: m - d = (1, -1, 2, 0); SE = (1, 0.5, 2, 1); n_i = 9
M = [3.0, 1.0, 6.0, 4.0]
D = [2.0, 2.0, 4.0, 4.0]
SE = [1.0, 0.5, 2.0, 1.0]


def test_mad_eq17_by_hand():
    assert metrics.mad(M, D) == pytest.approx((1 + 1 + 2 + 0) / 4)


def test_rmsd_eq18_by_hand():
    assert metrics.rmsd(M, D) == pytest.approx(math.sqrt((1 + 1 + 4 + 0) / 4))


def test_msad_eq19_by_hand():
    # |m-d|/SE = 1, 2, 1, 0
    assert metrics.msad(M, D, SE) == pytest.approx(1.0)
    # eq. 19 written with s_i and n_i: sum |m-d| sqrt(n_i) / (n s_i), s_i = SE sqrt(n_i)
    n_i = 9
    s_i = np.array(SE) * math.sqrt(n_i)
    eq19 = np.sum(np.abs(np.subtract(M, D)) * math.sqrt(n_i) / s_i) / len(M)
    assert metrics.msad(M, D, SE) == pytest.approx(eq19)


def test_rmssd_by_hand():
    assert metrics.rmssd(M, D, SE) == pytest.approx(math.sqrt((1 + 4 + 1 + 0) / 4))


def test_pw95ci_by_hand():
    # half-widths t(0.975, 8) * SE = 2.306*(1, .5, 2, 1) = 2.306, 1.153, 4.612, 2.306
    # |m-d| = 1, 1, 2, 0 -> all four inside
    assert metrics.pw95ci(M, D, SE, 9) == 100.0
    # n_i = 2: t = 12.706; shrink SE so that only the zero deviation is inside
    assert metrics.pw95ci(M, D, [0.01] * 4, 2) == 25.0
    assert metrics.ci95_halfwidth(1.0, 9) == pytest.approx(2.306004, abs=1e-6)


def test_pw95ci_boundary_inclusive():
    half = metrics.ci95_halfwidth(1.0, 9)
    assert metrics.pw95ci([half], [0.0], [1.0], 9) == 100.0


def test_r2_against_scipy():
    rng = np.random.default_rng(1)
    d = rng.normal(size=20)
    m = 0.8 * d + rng.normal(scale=0.3, size=20)
    assert metrics.r2(m, d) == pytest.approx(stats.pearsonr(m, d)[0] ** 2, rel=1e-12)
    assert metrics.r2([1, 2, 3], [2, 4, 6]) == pytest.approx(1.0)
    assert math.isnan(metrics.r2([1, 1, 1], [1, 2, 3]))


def test_against_numpy_random():
    rng = np.random.default_rng(2)
    d = rng.normal(3000, 1000, 9)
    m = d + rng.normal(0, 300, 9)
    se = rng.uniform(80, 180, 9)
    g = metrics.goodness_of_fit(m, d, se, 9)
    assert isinstance(g, metrics.GoodnessOfFit)
    assert set(g.as_dict()) == {'r2', 'pw95ci_percent', 'mad', 'rmsd', 'msad', 'rmssd',
                                'points', 'undefined'}
    assert g.points == 9 and g.undefined == {}
    assert g.mad == pytest.approx(np.mean(np.abs(m - d)))
    assert g.rmsd == pytest.approx(np.sqrt(np.mean((m - d) ** 2)))
    assert g.msad == pytest.approx(np.mean(np.abs(m - d) / se))
    assert g.rmssd == pytest.approx(np.sqrt(np.mean(((m - d) / se) ** 2)))
    inside = np.abs(m - d) <= stats.t.ppf(0.975, 8) * se
    assert g.pw95ci_percent == pytest.approx(100 * inside.mean())
    assert g.r2 == pytest.approx(np.corrcoef(m, d)[0, 1] ** 2)


@pytest.mark.parametrize('bad_se', [0.0, -1.0, math.nan, math.inf])
def test_goodness_of_fit_degenerate_se_is_undefined_not_an_error(bad_se):
    """goodness_of_fit never raises for degenerate data: the SE-scaled measures are NaN with
    the reason; the unscaled ones are still computed."""
    se = [1.0, bad_se, 2.0, 1.0]
    g = metrics.goodness_of_fit(M, D, se, 9)
    for k in ('pw95ci_percent', 'msad', 'rmssd'):
        assert math.isnan(getattr(g, k)), k
        assert 'point 2' in g.undefined[k], g.undefined
    assert set(g.undefined) == {'pw95ci_percent', 'msad', 'rmssd'}
    assert g.mad == pytest.approx(metrics.mad(M, D))
    assert g.rmsd == pytest.approx(metrics.rmsd(M, D))
    assert g.r2 == pytest.approx(metrics.r2(M, D)) and g.points == 4
    # the single measures still refuse such an SE
    with pytest.raises(ValueError):
        metrics.msad(M, D, se)


def test_goodness_of_fit_constant_series_r2_undefined():
    g = metrics.goodness_of_fit([1.0, 1.0, 1.0], [1.0, 2.0, 3.0], 1.0, 9)
    assert math.isnan(g.r2) and 'r2' in g.undefined
    assert set(g.undefined) == {'r2'} and math.isfinite(g.msad)


def test_table5_style_values_from_paper_numbers():
    """Pw95CI over table 2 with its own CI column half-width (t·SE)."""
    se = np.array([0.095, 0.116, 0.082, 0.121, 0.116, 0.175, 0.087, 0.114, 0.141])
    ci = np.array([0.2179, 0.2684, 0.1891, 0.2797, 0.2680, 0.4029, 0.2003, 0.2636, 0.3249])
    # table 2's CI is t(0.975, 8)*SE to the rounding of SE
    np.testing.assert_allclose(metrics.ci95_halfwidth(se, 9), ci, atol=0.0015)


def test_errors():
    with pytest.raises(ValueError):
        metrics.mad([1, 2], [1])
    with pytest.raises(ValueError):
        metrics.mad([], [])
    with pytest.raises(ValueError):
        metrics.msad([1], [1], [0.0])
    with pytest.raises(ValueError):
        metrics.ci95_halfwidth(1.0, 1)


def test_r2_two_points_and_constant_series_without_warnings():
    """r² of two points that differ is 1 (the line through them); a constant series (either
    side) has no correlation: NaN, found before numpy's division by zero (no RuntimeWarning)
    whatever its size or its value; a series with a range of exactly 1 is not constant."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert metrics.r2([1.0, 2.0], [3.0, 5.0]) == pytest.approx(1.0)
        assert metrics.r2([0.0, 1.0, 0.5], [0.0, 2.0, 1.2]) == pytest.approx(
            stats.pearsonr([0.0, 1.0, 0.5], [0.0, 2.0, 1.2])[0] ** 2)
        assert metrics.r2([0.0, 1.0, 0.5], [5.0, 6.0, 5.5]) == pytest.approx(1.0)
        for m, d in (([2.0, 2.0, 2.0], [1.0, 2.0, 4.0]), ([1.0, 2.0, 4.0], [7.0, 7.0, 7.0]),
                     ([1.0, 1.0], [1.0, 1.0]), ([3.0], [4.0])):
            assert math.isnan(metrics.r2(m, d)), (m, d)
        g = metrics.goodness_of_fit([2.0, 2.0, 2.0], [1.0, 2.0, 4.0], 1.0, 9)
        assert math.isnan(g.r2) and 'r2' in g.undefined


def test_goodness_of_fit_is_immutable():
    import dataclasses
    g = metrics.goodness_of_fit(M, D, SE, 9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.mad = 0.0


def test_undefined_names_the_first_bad_standard_error():
    g = metrics.goodness_of_fit(M, D, [1.0, 0.0, -2.0, 1.0], 9)
    why = g.undefined['msad']
    assert 'standard error 0 at point 2' in why and '2 of 4 points' in why
