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
