"""Slip rules: every input has a defined result."""
import math

import numpy as np
import pytest

from tire_traction.analysis.slip import SlipStatus, slip_ratio, slip_ratio_array


def test_ordinary_slip():
    s, st = slip_ratio(2.0, 0.79 * 2.0 * 0.8, 0.79)
    assert st is SlipStatus.OK and s == pytest.approx(0.2)


@pytest.mark.parametrize("w,v,r,status", [
    (math.nan, 1.0, 0.79, SlipStatus.INVALID),
    (2.0, math.inf, 0.79, SlipStatus.INVALID),
    (2.0, 1.0, 0.0, SlipStatus.INVALID),
    (2.0, 1.0, -0.79, SlipStatus.INVALID),
    (0.0, 0.0, 0.79, SlipStatus.STANDSTILL),
    (0.01, 0.0, 0.79, SlipStatus.STANDSTILL),
    (-2.0, -1.0, 0.79, SlipStatus.REVERSING),
    (2.0, -1.0, 0.79, SlipStatus.REVERSING),
    (1.0, 1.5, 0.79, SlipStatus.SKID),
    ("x", 1.0, 0.79, SlipStatus.INVALID),
])
def test_undefined_slip_is_nan_with_status(w, v, r, status):
    s, st = slip_ratio(w, v, r)
    assert st is status and math.isnan(s)


def test_tiny_negative_slip_is_clamped_to_zero():
    s, st = slip_ratio(1.0, 0.79 * 1.005, 0.79)
    assert st is SlipStatus.OK and s == 0.0


# ground faster than the wheel by x (s = -x): the documented skid tolerance is 1 % of slip
# (the slip module's rule table): noise up to 1 % is s = 0, beyond it is a skid.  Both sides
# of the boundary, and values a tolerance 5x looser (5 %) or 2x looser would take as OK.
NOISE = [0.0, 0.001, 0.005, 0.0099]
SKIDS = [0.0101, 0.015, 0.02, 0.03, 0.049, 0.2]


@pytest.mark.parametrize("x", NOISE)
def test_ground_faster_within_one_percent_is_zero_slip(x):
    for w, v, r, linear in ((1.0, 1.0 + x, 1.0, False), (2.0, 2.0 * 0.79 * (1 + x), 0.79, False),
                            (1.8, 1.8 * (1 + x), 123.0, True)):
        s, st = slip_ratio(w, v, r, wheel_is_linear=linear)
        assert st is SlipStatus.OK and s == 0.0, (x, w, v, r)


@pytest.mark.parametrize("x", SKIDS)
def test_ground_faster_beyond_one_percent_is_a_skid(x):
    for w, v, r, linear in ((1.0, 1.0 + x, 1.0, False), (2.0, 2.0 * 0.79 * (1 + x), 0.79, False),
                            (1.8, 1.8 * (1 + x), 123.0, True)):
        s, st = slip_ratio(w, v, r, wheel_is_linear=linear)
        assert st is SlipStatus.SKID and math.isnan(s), (x, w, v, r)


def test_skid_tolerance_array_same_boundary():
    x = np.array(NOISE + SKIDS)
    s, st = slip_ratio_array(np.full(x.size, 2.0), 2.0 * 0.79 * (1 + x), 0.79)
    n = len(NOISE)
    assert st[:n].tolist() == [SlipStatus.OK] * n and s[:n].tolist() == [0.0] * n
    assert st[n:].tolist() == [SlipStatus.SKID] * len(SKIDS) and np.isnan(s[n:]).all()


def test_skid_tolerance_is_a_parameter():
    # the keyword moves the boundary both ways (2 % ground excess: skid at 1 %, noise at 5 %)
    assert slip_ratio(1.0, 1.02, 1.0)[1] is SlipStatus.SKID
    assert slip_ratio(1.0, 1.02, 1.0, skid_tolerance=0.05) == (0.0, SlipStatus.OK)
    assert slip_ratio(1.0, 1.005, 1.0, skid_tolerance=0.001)[1] is SlipStatus.SKID
    s, st = slip_ratio_array([1.0, 1.0], [1.02, 1.005], 1.0, skid_tolerance=0.01)
    assert st.tolist() == [SlipStatus.SKID, SlipStatus.OK]


def test_wheel_based_linear_speed():
    s, st = slip_ratio(2.0, 1.5, 123.0, wheel_is_linear=True)
    assert st is SlipStatus.OK and s == pytest.approx(0.25)


def test_array_matches_scalar():
    rng = np.random.default_rng(1)
    w = rng.uniform(-1, 4, 500)
    v = rng.uniform(-0.5, 3, 500)
    w[::17] = np.nan
    s, st = slip_ratio_array(w, v, 0.79)
    for i in range(500):
        si, sti = slip_ratio(w[i], v[i], 0.79)
        assert st[i] == sti
        assert (math.isnan(si) and math.isnan(s[i])) or si == pytest.approx(s[i])


# ----------------------------------------------------------------- the exact boundaries
# (values chosen exactly representable, so each comparison meets its boundary exactly)
def test_boundaries_are_those_of_the_rule_table():
    # skid: -tol <= s < 0 is noise (s = 0); s = -tol exactly is still noise
    assert slip_ratio(1.0, 1.5, 1.0, skid_tolerance=0.5) == (0.0, SlipStatus.OK)
    assert slip_ratio(1.0, 1.5000001, 1.0, skid_tolerance=0.5)[1] is SlipStatus.SKID
    # standstill: omega r < min_speed; omega r = min_speed exactly is moving
    assert slip_ratio(0.25, 0.125, 1.0, min_speed=0.25) == (0.5, SlipStatus.OK)
    assert slip_ratio(0.2499999, 0.125, 1.0, min_speed=0.25)[1] is SlipStatus.STANDSTILL
    # reversing: v < -min_speed; v = -min_speed exactly is not reversing (s clipped to 1)
    assert slip_ratio(2.0, -0.25, 1.0, min_speed=0.25) == (1.0, SlipStatus.OK)
    assert slip_ratio(2.0, -0.2500001, 1.0, min_speed=0.25)[1] is SlipStatus.REVERSING
    # s = 0 exactly (no slip at all) is ordinary
    assert slip_ratio(2.0, 2.0, 1.0) == (0.0, SlipStatus.OK)


def test_array_boundaries_are_the_scalar_ones():
    w = np.array([1.0, 1.0, 0.25, 0.2499999, 2.0, 2.0, 2.0])
    v = np.array([1.5, 1.5000001, 0.125, 0.125, -0.25, -0.2500001, 2.0])
    s, st = slip_ratio_array(w, v, 1.0, min_speed=0.25, skid_tolerance=0.5)
    assert st.tolist() == [SlipStatus.OK, SlipStatus.SKID, SlipStatus.OK, SlipStatus.STANDSTILL,
                           SlipStatus.OK, SlipStatus.REVERSING, SlipStatus.OK]
    np.testing.assert_array_equal(s[[0, 2, 4, 6]], [0.0, 0.5, 1.0, 0.0])
    for wi, vi, si, sti in zip(w, v, s, st):
        ref = slip_ratio(wi, vi, 1.0, min_speed=0.25, skid_tolerance=0.5)
        assert int(sti) == int(ref[1]) and (si == ref[0] or math.isnan(ref[0]))


def test_statuses_are_five_distinct_members():
    # the counters (/diagnostics status_*) are keyed by name: five names, five codes
    assert [s.name for s in SlipStatus] == ['OK', 'STANDSTILL', 'SKID', 'REVERSING', 'INVALID']
    assert len({int(s) for s in SlipStatus}) == 5


def test_rule_options_are_keyword_only():
    for f in (slip_ratio, slip_ratio_array):
        with pytest.raises(TypeError):
            f(2.0, 1.5, 0.79, 0.05)                 # min_speed only by name
