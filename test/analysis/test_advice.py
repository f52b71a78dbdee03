"""Slip advice: the optimum of tractive efficiency, the words, the live advisor."""
import math

import numpy as np
import pytest

from tire_traction.analysis.advice import (LEVEL_OK, LEVEL_STALE, LEVEL_WARN, SlipAdvisor,
                                           SlipOptimum, advise, optimal_slip)
from tire_traction.config import build_model, defaults


@pytest.mark.parametrize("kind", ["constant", "elliptic", "brixius", "wismer_luth"])
@pytest.mark.parametrize("soil", [{}, {"soil.cohesion_kpa": 12.0, "soil.shear_modulus_m": 0.03,
                                       "soil.cone_index_kpa": 450.0}])
def test_optimal_slip_is_the_argmax_of_efficiency_to_1e_4(kind, soil):
    p = defaults()
    p.update(soil)
    m = build_model(p, kind)
    o = optimal_slip(m)
    assert o.found and not o.at_bound
    # a 1e-5 grid: its argmax is within 1e-5 of the true one; the brief asks 1e-4
    s = np.linspace(0.0, 0.6, 60001)
    te = m.efficiency(s)
    k = int(np.argmax(te))
    assert abs(o.slip - s[k]) <= 1e-4
    assert o.efficiency >= te[k] - 1e-12          # no grid point is better
    assert o.efficiency == pytest.approx(float(m.efficiency(o.slip)), rel=1e-9)


def test_optimum_of_the_papers_soil_is_between_the_papers_slips():
    o = optimal_slip(build_model(defaults()))
    # TE on the paper's soil peaks at 13.4 % slip (checked against the 1e-5 grid above)
    assert 0.13 < o.slip < 0.14 and 0.66 < o.efficiency < 0.69


class _Curve:
    def __init__(self, f):
        self.f = f

    def efficiency(self, s):
        return self.f(np.asarray(s, dtype=float))


def test_no_pull_anywhere_is_not_an_optimum():
    o = optimal_slip(_Curve(lambda s: np.zeros_like(s)))
    assert not o.found and math.isnan(o.slip) and "no net pull" in o.reason
    o = optimal_slip(_Curve(lambda s: np.full_like(s, np.nan)))
    assert not o.found and "not finite" in o.reason


def test_efficiency_rising_to_the_end_is_flagged_at_bound():
    o = optimal_slip(_Curve(lambda s: s))
    assert o.found and o.at_bound and o.slip == pytest.approx(0.6, abs=1e-6)


def test_advice_words_of_the_issue():
    best = SlipOptimum(0.12, 0.72)
    a = advise(0.27, best, efficiency=0.61)
    assert a.level == LEVEL_WARN
    assert a.message.startswith("slip 27 %, best 12 % on this soil: reduce draft or add "
                                "ballast")
    assert "TE 0.61, best 0.72" in a.message
    b = advise(0.04, best)
    assert b.level == LEVEL_WARN and "increase draft or remove ballast" in b.message
    c = advise(0.13, best, soil="with the configured soil values")
    assert c.level == LEVEL_OK and c.message == ("slip 13 %, best 12 % with the configured "
                                                 "soil values")
    assert dict(a.values)["state"] == "above" and dict(b.values)["state"] == "below"


@pytest.mark.parametrize("slip, level", [(0.1699, LEVEL_OK), (0.1701, LEVEL_WARN),
                                         (0.0901, LEVEL_OK), (0.0899, LEVEL_WARN)])
def test_margins_are_the_thresholds(slip, level):
    # s* = 0.12, high margin 0.05 (WARN above 0.17), low margin 0.03 (WARN below 0.09)
    assert advise(slip, SlipOptimum(0.12, 0.7), high_margin=0.05,
                  low_margin=0.03).level == level


def test_no_optimum_is_said():
    a = advise(0.2, SlipOptimum(math.nan, math.nan, False, reason="no net pull"))
    assert a.level == LEVEL_WARN and "no slip advice: no net pull" in a.message
    assert math.isnan(a.vector[0])


def test_advisor_averages_working_periods_and_restarts_after_a_turn():
    m = build_model(defaults())
    o = optimal_slip(m)
    adv = SlipAdvisor(high_margin=0.05, low_margin=0.05, averaging_s=10.0)
    for _ in range(20):
        adv.add_slip(0.10)
        adv.add_force(3000.0)
    a = adv.report(0.0, o, m)
    assert a.slip == pytest.approx(0.10) and a.level == LEVEL_OK
    for _ in range(20):
        adv.add_slip(0.30)
        adv.add_force(3000.0)
    a = adv.report(10.0, o, m)              # dt = tau: 1 - 1/e of the step
    assert a.slip == pytest.approx(0.10 + (1 - math.exp(-1)) * 0.20, rel=1e-12)
    assert a.level == LEVEL_WARN and "reduce draft" in a.message
    x, y, z = a.vector
    assert (x, y) == (o.slip, o.efficiency)
    assert z == pytest.approx(m.predict_one(a.slip)[1], rel=1e-12)
    # a headland turn: the plough lifted, no advice, the average forgotten
    for _ in range(20):
        adv.add_slip(0.03)
        adv.add_force(20.0)
    t = adv.report(11.0, o, m)
    assert t.level == LEVEL_OK and "not working" in t.message and math.isnan(adv.slip)
    for _ in range(5):
        adv.add_slip(0.14)
        adv.add_force(2500.0)
    assert adv.report(12.0, o, m).slip == pytest.approx(0.14)
    assert adv.report(13.0, o, m).level == LEVEL_STALE      # nothing in that period


def test_advisor_without_averaging_takes_the_period_mean():
    adv = SlipAdvisor(averaging_s=0.0)
    for s in (0.1, 0.2):
        adv.add_slip(s)
        adv.add_force(1000.0)
    adv.report(0.0, SlipOptimum(0.12, 0.7))
    adv.add_slip(0.3)
    adv.add_force(1000.0)
    assert adv.report(1.0, SlipOptimum(0.12, 0.7)).slip == pytest.approx(0.3)


def test_levels_are_the_diagnostics_levels_of_the_node():
    from tire_traction.estimator import outputs
    assert (LEVEL_OK, LEVEL_WARN, LEVEL_STALE) == (outputs.LEVEL_OK, outputs.LEVEL_WARN,
                                                   outputs.LEVEL_STALE)


def test_bad_margins_raise():
    with pytest.raises(ValueError, match="high_margin"):
        SlipAdvisor(high_margin=-0.1)


class _Closed:
    """TE(s) = s e^(-s / a): its maximum is at s = a, TE = a / e (closed form); with
    predict_one as the wheel models have it (the refinement's plain-float path)."""

    def __init__(self, a):
        self.a = a
        self.calls = 0

    def efficiency(self, s):
        s = np.asarray(s, dtype=float)
        return s * np.exp(-s / self.a)

    def predict_one(self, s):
        self.calls += 1
        return 0.0, s * math.exp(-s / self.a)


@pytest.mark.parametrize("a", [0.0137, 0.1, 0.2345, 0.4])
def test_optimum_of_a_closed_form_curve(a):
    """The optimum of TE(s) = s exp(-s/a) is s* = a, TE* = a/e: found to 1e-6 in slip
    (the documented tolerance), TE to rounding, through predict_one, not at the bound."""
    m = _Closed(a)
    o = optimal_slip(m)
    assert o.found and not o.at_bound and o.reason == ""
    assert abs(o.slip - a) <= 1e-6
    assert o.efficiency == pytest.approx(a / math.e, rel=1e-11)
    assert m.calls > 3                                    # refined on the plain-float path
    # a search range ending before the maximum: at the bound, the end of the range
    h = optimal_slip(_Closed(0.5), hi=0.3)
    assert h.found and h.at_bound and h.slip == pytest.approx(0.3, abs=2e-7)
    with pytest.raises(ValueError):
        optimal_slip(m, hi=0.0)
    with pytest.raises(ValueError):
        optimal_slip(m, hi=1.5)


def test_advice_boundaries_exactly_and_the_documented_defaults():
    """WARN strictly beyond s* + high margin or s* - low margin (exactly representable
    values: at the margin it is OK); the defaults 5 / 5 points, 10 s, 500 N, the search to
    0.6; the numbers behind the words."""
    from tire_traction.analysis.advice import SLIP_SEARCH_MAX
    from tire_traction.config import AdviceSettings
    best = SlipOptimum(0.125, 0.75)
    assert advise(0.1875, best, high_margin=0.0625).level == LEVEL_OK
    assert advise(0.1875 + 2 ** -40, best, high_margin=0.0625).level == LEVEL_WARN
    assert advise(0.0625, best, low_margin=0.0625).level == LEVEL_OK
    assert advise(0.0625 - 2 ** -40, best, low_margin=0.0625).level == LEVEL_WARN
    assert advise(0.175, best).level == LEVEL_OK and advise(0.1751, best).level == LEVEL_WARN
    assert advise(0.075, best).level == LEVEL_OK and advise(0.0749, best).level == LEVEL_WARN
    a = advise(0.2, best, high_margin=0.05, low_margin=0.04, efficiency=0.7)
    assert dict(a.values) == {'slip': '0.2000', 'efficiency': '0.7000',
                              'optimal_slip': '0.1250', 'optimal_efficiency': '0.7500',
                              'high_margin': '0.0500', 'low_margin': '0.0400',
                              'state': 'above'}
    assert a.vector == (0.125, 0.75, 0.7)
    adv = SlipAdvisor()
    assert (adv.high_margin, adv.low_margin, adv.averaging_s, adv.force_threshold_n) == (
        0.05, 0.05, 10.0, 500.0)
    assert SLIP_SEARCH_MAX == 0.6
    s = AdviceSettings(slip_high_margin=0.03, slip_low_margin=0.02, averaging_s=4.0)
    adv = SlipAdvisor.from_settings(s, 750.0)
    assert (adv.high_margin, adv.low_margin, adv.averaging_s, adv.force_threshold_n) == (
        0.03, 0.02, 4.0, 750.0)


def test_advisor_fold_by_hand():
    """SlipAdvisor.fold against the rule written out: working when at least half of the
    period's forces are at or above the threshold (exactly half and exactly the threshold
    count); the average moves by 1 - exp(-dt / tau) of the step; a period stamped before
    the last one (time went back) moves it by nothing; no valid slip: STALE and
    forgotten; the current TE is the model's at the average."""
    m = _Closed(0.15)
    o = optimal_slip(m)
    adv = SlipAdvisor(averaging_s=4.0, force_threshold_n=500.0)
    a = adv.fold(1.0, 4, 0.4, 4, 2, o, m)          # 2 of 4 working: working
    assert a.slip == pytest.approx(0.1, rel=1e-15) and a.efficiency == m.predict_one(0.1)[1]
    a = adv.fold(3.0, 2, 0.6, 2, 1, o, m)          # dt 2 s: 1 - e^-0.5 of (0.3 - 0.1)
    want = 0.1 + (1 - math.exp(-0.5)) * 0.2
    assert a.slip == pytest.approx(want, rel=1e-14)
    a = adv.fold(2.0, 1, 0.5, 1, 1, o, m)          # stamped before: dt < 0, no move
    assert a.slip == pytest.approx(want, rel=1e-14)
    a = adv.fold(4.0, 3, 0.3, 3, 1, o, m)          # 1 of 3 working: not working
    assert a.level == LEVEL_OK and 'not working' in a.message and math.isnan(adv.slip)
    assert a.message == 'not working (drawbar force below 500 N): no slip advice'
    assert dict(a.values) == {'slip': '0.1000', 'state': 'not working'}
    assert adv.fold(5.0, 0, 0.0, 5, 5, o, m).level == LEVEL_STALE
    a = adv.fold(6.0, 1, 0.2, 0, 0, o, m)          # no force at all: not working
    assert 'not working' in a.message
    adv.add_force(500.0)                            # exactly the threshold: working
    adv.add_force(499.9)
    adv.add_slip(0.25)
    a = adv.report(7.0, o, m)
    assert a.slip == 0.25 and a.level == LEVEL_WARN
    adv.reset()
    assert math.isnan(adv.slip)
    a = adv.fold(1.0, 1, 0.05, 1, 1, o, m)          # after a reset: no history at all
    assert a.slip == 0.05
    adv.add_slip(0.2)
    adv.add_force(3000.0)
    adv.reset()                                     # the period's counters go too
    adv.add_slip(0.1)
    adv.add_force(3000.0)
    assert adv.report(9.0, o, m).slip == 0.1
    a = adv.fold(10.0, 4, 0.4, 4, 0, o, m)          # not working: the period's mean quoted
    assert a.slip == pytest.approx(0.1, rel=1e-15)

    class Raises(_Closed):
        def predict_one(self, s):
            raise ZeroDivisionError
    a = SlipAdvisor().fold(1.0, 1, 0.12, 1, 1, o, Raises(0.15))    # no TE: still advised
    assert a.slip == 0.12 and math.isnan(a.efficiency) and a.level == LEVEL_OK


def test_optimum_refusals_say_why_and_are_not_at_a_bound():
    """No optimum: found False, at_bound False, NaN, and the reason in words (an efficiency
    that raises, one that is not finite, no pull in the range -- with the range in %)."""
    class Raises:
        def efficiency(self, s):
            raise ZeroDivisionError("division by zero")
    o = optimal_slip(Raises())
    assert (o.found, o.at_bound) == (False, False) and math.isnan(o.slip)
    assert o.reason == "efficiency failed: division by zero"
    o = optimal_slip(_Curve(lambda s: np.zeros_like(s)), hi=0.5)
    assert (o.found, o.at_bound, o.reason) == (False, False, "no net pull at any slip up to "
                                               "50 %")
    o = optimal_slip(_Curve(lambda s: np.where(s > 0.3, np.inf, s)))
    assert (o.found, o.at_bound) == (False, False)
    assert o.reason == "the model's tractive efficiency is not finite over 0..0.6"
    assert optimal_slip(_Closed(0.1)).reason == ""


def test_percentages_in_the_words():
    """Slips in the words are whole percent of the 0-1 ratio (0.99 -> 99 %, 0.125 -> 12 %)."""
    a = advise(0.99, SlipOptimum(0.125, 0.7))
    assert a.message.startswith("slip 99 %, best 12 % on this soil: reduce draft")
