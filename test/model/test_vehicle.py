"""The tractor level (tire_traction.model.vehicle): hand-computed ASAE D497 examples with the
Brixius equations (2WD, MFWD with lead, weight transfer), the reduction to the single-wheel
model, every model kind per axle, the fixed point and the load table's interpolation error.

The D497 references are computed here from the equations themselves (Brixius 1987 as in
ASAE D497; the tractor rules of Zoz & Grisso 2003), with scipy's brentq for the weight
transfer -- not from the package's code."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tire_traction.config import build_model, build_tractor, defaults
from tire_traction.config.node import DEFAULT_ROLLING_RADIUS_M as R     # [m]
from tire_traction.errors import ModelError
from tire_traction.model import MODEL_KINDS
from tire_traction.model.vehicle import Axle, TractorModel, Vehicle

CI = 600e3                                  # Pa, a softer soil than the paper's
REAR = {'d': 1.58, 'b': 0.37, 'h': 0.307, 'delta': 0.02}   # the paper's 14.00-38 (defaults)
FRONT = {'d': 1.10, 'b': 0.28, 'h': 0.22, 'delta': 0.015}
FRONT_PARAMS = {'axle.front.tyre.outer_diameter_m': 1.10, 'axle.front.tyre.section_width_m': 0.28,
                'axle.front.tyre.contact_width_m': 0.24, 'axle.front.tyre.section_height_m': 0.22,
                'axle.front.tyre.deflection_m': 0.015}


# --------------------------------------------------------------- Brixius by hand (D497)
def bn(t, w):
    """Brixius wheel numeric Bn = (CI b d / W)(1 + 5 delta/h)/(1 + 3 b/d)."""
    return (CI * t['b'] * t['d'] / w) * (1 + 5 * t['delta'] / t['h']) / (1 + 3 * t['b'] / t['d'])


def gt(t, w, s):
    """Gross traction GT = W [0.88 (1 - e^(-0.1 Bn))(1 - e^(-7.5 s)) + 0.04]."""
    return w * (0.88 * (1 - math.exp(-0.1 * bn(t, w))) * (1 - math.exp(-7.5 * s)) + 0.04)


def mr(t, w, s):
    """Motion resistance MR = W [1/Bn + 0.04 + 0.5 s / sqrt(Bn)]."""
    b = bn(t, w)
    return w * (1 / b + 0.04 + 0.5 * s / math.sqrt(b))


def params(**vehicle):
    p = defaults()
    p['soil.cone_index_kpa'] = CI / 1e3
    v = {'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.5, 'vehicle.hitch_height_m': 0.5,
         'axle.front.static_load_kn': 15.0, 'axle.rear.static_load_kn': 30.0, **FRONT_PARAMS}
    v.update(vehicle)
    return p, v


def hand_2wd(s, L=2.5, h=0.5, wf0=15e3, wr0=30e3):
    """2WD: rear driven (2 wheels), front undriven (2 wheels, MR at zero slip)."""
    def pull(P):
        wf, wr = wf0 - P * h / L, wr0 + P * h / L
        return 2 * (gt(REAR, wr / 2, s) - mr(REAR, wr / 2, s)) - 2 * mr(FRONT, wf / 2, 0.0)
    P = brentq(lambda x: pull(x) - x, -45e3, 45e3, xtol=1e-9)
    wf, wr = wf0 - P * h / L, wr0 + P * h / L
    te = P / (2 * gt(REAR, wr / 2, s) / (1 - s))
    return P, te, wf, wr


def hand_mfwd(s, lead, L=2.5, h=0.5, wf0=15e3, wr0=30e3):
    """MFWD: both axles driven, the front slip from the lead at the same ground speed."""
    sf = 1 - (1 - s) / (1 + lead)

    def pull(P):
        wf, wr = wf0 - P * h / L, wr0 + P * h / L
        return (2 * (gt(REAR, wr / 2, s) - mr(REAR, wr / 2, s))
                + 2 * (gt(FRONT, wf / 2, sf) - mr(FRONT, wf / 2, sf)))
    P = brentq(lambda x: pull(x) - x, -45e3, 45e3, xtol=1e-9)
    wf, wr = wf0 - P * h / L, wr0 + P * h / L
    te = P / (2 * gt(REAR, wr / 2, s) / (1 - s) + 2 * gt(FRONT, wf / 2, sf) / (1 - sf))
    return P, te, sf, wf, wr


@pytest.mark.parametrize('s', [0.05, 0.10, 0.15, 0.25])
def test_d497_2wd_brixius_by_hand(s):
    """2WD, Brixius on both axles, weight transfer P h/L by fixed point: the tractor's pull,
    tractive efficiency and axle loads equal the hand computation (to 1e-6 N with full
    solves at the exact loads; within the load table's measured error otherwise)."""
    p, v = params()
    tm = build_tractor(p, v, 'brixius')
    P, te, wf, wr = hand_2wd(s)
    ex = tm.solve(s, exact=True)
    assert ex.drawbar_pull == pytest.approx(P, abs=1e-6)
    assert ex.tractive_efficiency == pytest.approx(te, rel=1e-10)
    assert ex.front_load == pytest.approx(wf, abs=1e-6)
    assert ex.rear_load == pytest.approx(wr, abs=1e-6)
    assert ex.front_load + ex.rear_load == pytest.approx(45e3, abs=1e-6)   # weight kept
    st = tm.solve(s)                       # the load tables (the estimator's path)
    err = sum(2 * e['net_n'] for e in tm.table_error().values())    # 2 wheels per axle
    assert abs(st.drawbar_pull - P) <= err * 1.5 + 1e-6
    assert st.tractive_efficiency == pytest.approx(te, rel=1e-4)
    assert st.front.driven is False and st.front.gross_traction == 0.0
    assert st.front.net_traction == pytest.approx(-2 * mr(FRONT, st.front_load / 2, 0.0), rel=1e-4)


@pytest.mark.parametrize('s,lead', [(0.08, 0.0), (0.12, 0.03), (0.20, 0.05)])
def test_d497_mfwd_brixius_with_lead_by_hand(s, lead):
    """MFWD with a kinematic lead: 1 - s_f = (1 - s_r)/(1 + lead); pull from both axles;
    TE = P / sum(n GT / (1 - s)) with the two slips."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': lead})
    tm = build_tractor(p, v, 'brixius')
    P, te, sf, wf, wr = hand_mfwd(s, lead)
    ex = tm.solve(s, exact=True)
    assert ex.front_slip == pytest.approx(sf, abs=1e-15)
    assert ex.drawbar_pull == pytest.approx(P, abs=1e-6)
    assert ex.tractive_efficiency == pytest.approx(te, rel=1e-10)
    assert (ex.front_load, ex.rear_load) == (pytest.approx(wf, abs=1e-6),
                                             pytest.approx(wr, abs=1e-6))
    st = tm.solve(s)
    assert st.drawbar_pull == pytest.approx(P, rel=1e-4)
    assert st.iterations <= 8


@pytest.mark.parametrize('s,lead', [(0.1, 0.02), (0.22, 0.0)])
def test_mfwd_axle_states_are_wheel_totals_by_hand(s, lead):
    """solve()'s axle states are axle totals (wheels x per wheel) of the hand Brixius
    forces at the solved axle loads: gross traction, motion resistance, their difference the
    axle's net traction; the two nets add up to the pull."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': lead})
    st = build_tractor(p, v, 'brixius').solve(s, exact=True)
    P, _, sf, wf, wr = hand_mfwd(s, lead)
    for ax, t, w, slip in ((st.front, FRONT, wf, sf), (st.rear, REAR, wr, s)):
        assert ax.driven and ax.wheels == 2 and ax.slip == pytest.approx(slip, abs=1e-15)
        assert ax.load == pytest.approx(w, abs=1e-6)
        assert ax.wheel_load == pytest.approx(w / 2, abs=1e-6)
        assert ax.gross_traction == pytest.approx(2 * gt(t, w / 2, slip), abs=1e-6)
        assert ax.motion_resistance == pytest.approx(2 * mr(t, w / 2, slip), abs=1e-6)
        assert ax.net_traction == pytest.approx(ax.gross_traction - ax.motion_resistance,
                                                abs=1e-9)
    assert st.front.net_traction + st.rear.net_traction == pytest.approx(P, abs=1e-6)


def test_d497_weight_transfer_from_a_measured_pull():
    """Given the measured pull, the axle loads are static +- P h / L (no iteration) and the
    predicted pull is the hand sum at those loads."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': 0.02})
    tm = build_tractor(p, v, 'brixius')
    s, pm = 0.12, 9000.0
    wf, wr = 15e3 - pm * 0.5 / 2.5, 30e3 + pm * 0.5 / 2.5
    sf = 1 - (1 - s) / 1.02
    hand = (2 * (gt(REAR, wr / 2, s) - mr(REAR, wr / 2, s))
            + 2 * (gt(FRONT, wf / 2, sf) - mr(FRONT, wf / 2, sf)))
    st = tm.solve(s, pull=pm, exact=True)
    assert st.iterations == 0 and st.transfer_pull == pm
    assert (st.front_load, st.rear_load) == (wf, wr)
    assert st.drawbar_pull == pytest.approx(hand, abs=1e-6)
    r = tm.evaluate_one(s, math.nan, pm)        # the per-message path: the same, tabled
    assert r[4] == wf and r[6] == wr and r[9] == 0
    err = sum(2 * e['net_n'] for e in tm.table_error().values())
    assert abs(r[0] - hand) <= 1.5 * err + 1e-6


def _one_wheel(p, load_kn, kind):
    """A 'tractor' of one driven wheel at load_kn and no weight transfer."""
    v = {'vehicle.kind': 'tractor', 'vehicle.hitch_height_m': 0.0, 'axle.front.wheels': 0,
         'axle.rear.wheels': 1, 'axle.rear.static_load_kn': load_kn}
    return build_tractor(p, v, kind)


@pytest.mark.parametrize('kind', MODEL_KINDS)
def test_one_driven_wheel_without_transfer_is_the_single_wheel_model(kind):
    """One driven wheel, no front axle, h = 0: the tractor is the single-wheel model --
    bit for bit for the semi-empirical model (same floats, same order), to rounding for the
    baselines (their predict_one computes W (GT/W - MR/W), the tractor GT - MR)."""
    p = defaults()
    wheel = build_model(p, kind)
    tm = _one_wheel(p, p['tyre.load_kn'], kind)
    exact = kind in ('constant', 'elliptic')
    for s in np.linspace(0.0, 1.0, 41):
        net, eff = wheel.predict_one(s)
        P, te = tm.predict_one(s)
        if exact:
            assert (P, te) == (net, eff), s
        else:
            assert P == pytest.approx(net, rel=1e-12, abs=1e-9)
            assert te == pytest.approx(eff, rel=1e-12, abs=1e-12)
    s = np.linspace(0, 0.5, 11)
    np.testing.assert_allclose(tm.net_traction(s), wheel.net_traction(s), rtol=1e-12)
    np.testing.assert_allclose(tm.efficiency(s), wheel.efficiency(s), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('kind', MODEL_KINDS)
@pytest.mark.parametrize('balance', ['volume', 'load'])
def test_every_model_kind_per_axle(kind, balance):
    """Every wheel model works on each axle (the semi-empirical one with either deformation
    and either balance: the load re-solves the contact with 'load'); the tabled pull agrees
    with full solves at the exact loads within the tables' measured error."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': 0.02})
    p['model.balance'] = balance
    tm = build_tractor(p, v, kind)
    assert tm.kind == kind
    for name in ('front', 'rear'):
        w = tm.wheel_model(name)
        assert w.kind == kind and w.si.load == v[f'axle.{name}.static_load_kn'] * 1e3 / 2
    err = sum(2 * e['net_n'] for e in tm.table_error().values())
    for s in (0.05, 0.15, 0.3):
        st, ex = tm.solve(s), tm.solve(s, exact=True)
        assert math.isfinite(st.drawbar_pull) and st.drawbar_pull > 0
        assert abs(st.drawbar_pull - ex.drawbar_pull) <= 1.5 * err + 1e-6
        assert 0 < st.tractive_efficiency < 1


def test_fixed_point_is_consistent_and_bounded():
    """The converged pull P satisfies P = F(P): evaluating the axles at the loads it implies
    gives P back; the rear gains what the front loses (P h / L)."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': 0.02})
    tm = build_tractor(p, v)
    for s in (0.02, 0.1, 0.3, 0.6):
        st = tm.solve(s)
        again = tm.solve(s, pull=st.drawbar_pull)
        assert again.drawbar_pull == pytest.approx(st.drawbar_pull, abs=1e-5)
        assert st.rear_load - 30e3 == pytest.approx(st.drawbar_pull * 0.5 / 2.5, abs=1e-5)
        assert 15e3 - st.front_load == pytest.approx(st.drawbar_pull * 0.5 / 2.5, abs=1e-5)
        assert 1 <= st.iterations <= 10
        assert st.front.net_traction + st.rear.net_traction == pytest.approx(st.drawbar_pull)


def test_fixed_point_that_does_not_converge_raises(monkeypatch):
    p, v = params()
    tm = build_tractor(p, v)
    real = tm._evaluate
    monkeypatch.setattr(tm, '_evaluate', lambda sr, sf, P, exact=False:
                        (P + 1.0,) + real(sr, sf, P, exact)[1:])
    with pytest.raises(ModelError, match='did not converge'):
        tm.solve(0.1)


def test_load_table_interpolation_error_bound():
    """The load table (65 nodes over the transfer range) against full solves at every
    interval midpoint and slips 0..1.  Measured on this tractor (a small front tyre on soft
    soil, the worst case found; docs/tractor.md): net traction per wheel within 0.08 N
    (semi-empirical) and 0.20 N (Wismer-Luth front), 8.4e-5 of the wheel's gross traction at
    full slip at most.  The bounds, 0.4 N and 2e-4, are twice the largest measured value.
    The error falls as 1/N^2 (linear interpolation): 33 nodes give ~4x more."""
    p, v = params(**{'axle.front.driven': True})
    for kind in MODEL_KINDS:
        e65 = build_tractor(p, v, kind).table_error()
        e33 = build_tractor(p, v, kind, nodes=33).table_error()
        for name in ('front', 'rear'):
            assert e65[name]['net_n'] < 0.4, (kind, name, e65[name])
            assert e65[name]['relative'] < 2e-4, (kind, name, e65[name])
            assert 3.0 < e33[name]['net_n'] / e65[name]['net_n'] < 5.0
    # at the static wheel load the table is the wheel model itself
    tm = build_tractor(p, v)
    t = tm.tables['rear']
    w = tm.wheel_model('rear')
    for s in (0.0, 0.1, 0.4):
        assert t.forces(s, 15e3)[:2] == w.forces_one(s)


def test_no_transfer_and_undriven_front_without_wheels():
    """h = 0: loads stay static whatever the pull; a front axle without wheels adds nothing."""
    p, v = params(**{'vehicle.hitch_height_m': 0.0})
    tm = build_tractor(p, v)
    st = tm.solve(0.2)
    assert (st.front_load, st.rear_load) == (15e3, 30e3)
    assert st.iterations == 1
    p, v = params(**{'axle.front.wheels': 0})
    st = build_tractor(p, v).solve(0.2)
    assert st.front.net_traction == 0.0 and math.isnan(st.front_slip)
    assert (st.front.gross_traction, st.front.motion_resistance, st.front.load,
            st.front.wheel_load, st.front.wheels) == (0.0, 0.0, 0.0, 0.0, 0)


def test_vehicle_checks():
    a = Axle(10e3, False, 2, R)
    with pytest.raises(ModelError, match='rear axle must be driven'):
        Vehicle(2.5, 0.5, 0.0, a, Axle(20e3, False, 2, R))
    with pytest.raises(ModelError, match='wheelbase'):
        Vehicle(0.0, 0.5, 0.0, a, Axle(20e3, True, 2, R))
    v = Vehicle(2.5, 0.5, 0.02, a, Axle(20e3, True, 2, R))
    assert v.weight == 30e3 and v.transfer_ratio == pytest.approx(0.2)
    # a given pull moves P h / L = 1000 * 0.5 / 2.5 N from the front axle to the rear
    st = build_tractor(*params()).solve(0.1, pull=1000.0)
    assert (st.front_load, st.rear_load) == pytest.approx((15e3 - 200.0, 30e3 + 200.0),
                                                          rel=1e-12)


def test_tractor_arrays_follow_the_slip_rules():
    p, v = params()
    tm = build_tractor(p, v)
    assert isinstance(tm.net_traction(0.1), float)
    out = tm.net_traction(np.array([[0.1, np.nan]]))
    assert out.shape == (1, 2) and math.isnan(out[0, 1])
    assert tm.net_traction(1.5) == tm.net_traction(1.0)
    c = tm.curve(np.linspace(0, 0.5, 6))
    rows = c.rows()
    assert {'slip', 'front_slip', 'drawbar_pull_n', 'tractive_efficiency', 'front_load_n',
            'rear_load_n', 'rear_net_traction_n', 'rear_gross_traction_n',
            'rear_motion_resistance_n', 'front_net_traction_n'} <= set(rows[0])
    assert isinstance(repr(tm), str) and isinstance(tm, TractorModel)


# --------------------------------------------------------------- the per-message path by hand
def hand_point(s, sf=None, pull=None, *, lead=0.0, front_driven=True, L=2.5, h=0.5,
               wf0=15e3, wr0=30e3):
    """``TractorModel.evaluate_one`` written out from the D497 rules with the Brixius
    equations above (2 wheels per axle): slips clipped to [0, 1]; the front slip measured or
    from the lead; the loads of the measured pull or of the fixed point (brentq); the rear
    wheel's efficiency (1 - s) NT / GT.  Returns the same 11-tuple less the evaluation count
    and the clamp flag."""
    sr = min(max(s, 0.0), 1.0)
    if sf is None:
        sf = 1 - (1 - sr) / (1 + lead) if front_driven else math.nan
    if sf == sf:
        sf = min(max(sf, 0.0), 1.0)

    def axles(P):
        wf, wr = wf0 - P * h / L, wr0 + P * h / L
        g_r, m_r = gt(REAR, wr / 2, sr), mr(REAR, wr / 2, sr)
        if front_driven:
            g_f = gt(FRONT, wf / 2, sf)
            ntf = 2 * (g_f - mr(FRONT, wf / 2, sf))
        else:
            g_f, ntf = 0.0, -2 * mr(FRONT, wf / 2, 0.0)
        return wf, wr, g_r, m_r, g_f, ntf

    def pull_of(P):
        _, _, g_r, m_r, _, ntf = axles(P)
        return 2 * (g_r - m_r) + ntf

    P = pull_of(pull) if pull is not None else brentq(lambda x: pull_of(x) - x, -45e3, 45e3,
                                                      xtol=1e-9)
    wf, wr, g_r, m_r, g_f, ntf = axles(P if pull is None else pull)
    if P <= 0:
        te = 0.0
    elif front_driven:
        te = 0.0 if sr >= 1 or sf >= 1 else P / (2 * g_r / (1 - sr) + 2 * g_f / (1 - sf))
    else:
        te = 0.0 if sr >= 1 else (1 - sr) * P / (2 * g_r)
    ntw = g_r - m_r
    eff = (1 - sr) * ntw / g_r if ntw > 0 else 0.0
    return P, te, sf, ntf, wf, 2 * ntw, wr, ntw, eff


def _close(got, exp, err):
    """got (evaluate_one, load tables) against the hand values: forces within 1.5x the
    tables' measured error, ratios within that error relative to the force on top (1e-4)."""
    names = ('P', 'TE', 'front slip', 'front NT', 'front load', 'rear NT', 'rear load',
             'rear wheel NT', 'rear wheel eff')
    for k, (a, b) in enumerate(zip(got, exp)):
        if k == 2:
            assert (a == b) or (math.isnan(a) and math.isnan(b)), names[k]
        elif k in (1, 8):
            # a ratio of forces: the tables' error relative to the forces it is made of
            f = exp[0] if k == 1 else exp[7]
            rel = 1e-4 + (3.0 * err / abs(f) if f else 0.0)
            assert a == pytest.approx(b, rel=rel, abs=1e-9), names[k]
        else:
            assert abs(a - b) <= 1.5 * err + 1e-6, (names[k], a, b)


CASES = [  # (rear slip, measured front slip or None, measured pull or None)
    (0.12, None, None), (0.12, None, 8000.0), (-0.3, None, None), (0.0, None, 4000.0),
    (1.4, None, None), (1.0, None, 9000.0), (0.2, -0.15, None), (0.2, 1.3, None),
    (0.2, 0.05, 6000.0), (0.35, 1.0, None), (0.08, 0.0, None), (0.6, -2.0, 12000.0)]


@pytest.mark.parametrize('lead', [0.0, 0.04, -0.06])
def test_evaluate_one_is_the_hand_computation_mfwd(lead):
    """The estimator's per-message call, every element of what it returns, against
    ``hand_point`` (no call of the package's tractor code): rear and measured front slips
    below 0 and above 1 (clipped), a negative lead that puts the front slip from the lead
    below 0 at small rear slip (clipped), the measured pull (no iteration) or the fixed
    point."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': lead})
    tm = build_tractor(p, v, 'brixius')
    err = sum(2 * e['net_n'] for e in tm.table_error().values())
    assert err < 1.0
    for s, sf, pull in CASES + [(0.01, None, None), (0.03, None, 2000.0)]:
        got = tm.evaluate_one(s, math.nan if sf is None else sf,
                              math.nan if pull is None else pull)
        exp = hand_point(s, sf, pull, lead=lead)
        _close(got[:9], exp, err)
        assert got[9] == 0 if pull is not None else 2 <= got[9] <= 10, (s, sf, pull)
        assert got[10] is False
        st = tm.solve(s, sf, pull, exact=True)              # the exact path too
        assert st.drawbar_pull == pytest.approx(exp[0], abs=1e-6)
        assert st.front_slip == got[2] or math.isnan(st.front_slip)
        assert (st.front.load, st.rear.load) == (pytest.approx(exp[4], abs=1e-6),
                                                 pytest.approx(exp[6], abs=1e-6))
        assert st.tractive_efficiency == pytest.approx(exp[1], rel=1e-9, abs=1e-12)
        assert st.rear.net_traction == pytest.approx(exp[5], abs=1e-6)
        assert st.front.net_traction == pytest.approx(exp[3], abs=1e-6)
        sfe = st.front_slip
        assert st.front.gross_traction == pytest.approx(
            2 * gt(FRONT, exp[4] / 2, sfe), abs=1e-6)
        assert st.rear.gross_traction == pytest.approx(
            2 * gt(REAR, exp[6] / 2, st.slip), abs=1e-6)
        # the transfer the loads were computed with: the given pull, else the fixed point's
        assert st.transfer_pull == pytest.approx(exp[0] if pull is None else pull, abs=1e-5)


def test_evaluate_one_is_the_hand_computation_2wd():
    """2WD: the front rolls (MR at zero slip whatever front slip is given), TE is
    (1 - s) P / (n GT) of the rear, the front slip is NaN unless measured."""
    p, v = params()
    tm = build_tractor(p, v, 'brixius')
    err = sum(2 * e['net_n'] for e in tm.table_error().values())
    for s, sf, pull in CASES:
        got = tm.evaluate_one(s, math.nan if sf is None else sf,
                              math.nan if pull is None else pull)
        exp = hand_point(s, sf, pull, front_driven=False)
        _close(got[:9], exp, err)
        st = tm.solve(s, sf, pull, exact=True)
        assert st.front.gross_traction == 0.0 and not st.front.driven
        assert st.front.motion_resistance == pytest.approx(-exp[3], abs=1e-6)
        assert st.drawbar_pull == pytest.approx(exp[0], abs=1e-6)


def test_array_paths_are_the_per_message_path():
    """net_traction / efficiency / predict / curve over arrays: element by element the
    per-message values (NaN slip gives NaN, shape kept), the curve's axle arrays the
    states' and its rows the JSON layout of those values."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': 0.03})
    tm = build_tractor(p, v, 'brixius')
    s = np.array([[0.0, 0.07, np.nan], [0.3, 1.2, -0.1]])
    P, te = tm.predict(s)
    assert P.shape == te.shape == (2, 3)
    for idx in np.ndindex(s.shape):
        x = s[idx]
        if math.isnan(x):
            assert math.isnan(P[idx]) and math.isnan(te[idx])
            continue
        r = tm.evaluate_one(x)
        assert (P[idx], te[idx]) == (r[0], r[1])
        assert tm.net_traction(float(x)) == r[0] and tm.efficiency(float(x)) == r[1]
    grid = np.array([0.05, 0.15, 0.4])
    c = tm.curve(grid)
    rows = c.rows()
    for i, x in enumerate(grid):
        st = tm.solve(x)
        hp = hand_point(x, lead=0.03)
        assert c.drawbar_pull[i] == st.drawbar_pull and c.iterations[i] == st.iterations
        assert (c.front_load[i], c.rear_load[i]) == (st.front_load, st.rear_load)
        assert c.front_slip[i] == st.front_slip == pytest.approx(1 - (1 - x) / 1.03)
        assert c.tractive_efficiency[i] == st.tractive_efficiency
        for name in ('front', 'rear'):
            a = getattr(st, name)
            assert c.axles[name]['net_traction_n'][i] == a.net_traction
            assert c.axles[name]['gross_traction_n'][i] == a.gross_traction
            assert c.axles[name]['motion_resistance_n'][i] == a.motion_resistance
            assert c.axles[name]['load_n'][i] == a.load
            assert c.axles[name]['slip'][i] == a.slip
            assert rows[i][f'{name}_net_traction_n'] == a.net_traction
            assert rows[i][f'{name}_gross_traction_n'] == a.gross_traction
            assert rows[i][f'{name}_motion_resistance_n'] == a.motion_resistance
        assert rows[i]['drawbar_pull_n'] == st.drawbar_pull
        assert rows[i]['tractive_efficiency'] == st.tractive_efficiency
        assert (rows[i]['front_load_n'], rows[i]['rear_load_n']) == (st.front_load,
                                                                     st.rear_load)
        assert (rows[i]['slip'], rows[i]['front_slip']) == (x, st.front_slip)
        # and the hand computation
        err = sum(2 * e['net_n'] for e in tm.table_error().values())
        assert abs(st.drawbar_pull - hp[0]) <= 1.5 * err + 1e-6
        assert st.rear.gross_traction == pytest.approx(
            2 * gt(REAR, hp[6] / 2, x), abs=1.5 * err + 1e-6)
        assert st.rear.motion_resistance == pytest.approx(
            2 * mr(REAR, hp[6] / 2, x), abs=1.5 * err + 1e-6)


# --------------------------------------------------------------- the load table by hand
def _wheel(kind='semi_empirical', load_kn=11.75):
    p = defaults()
    p['tyre.load_kn'] = load_kn
    return build_model(p, kind)


@pytest.mark.parametrize('kind', ['semi_empirical', 'brixius'])
def test_load_table_grid_and_interpolation_by_hand(kind):
    """LoadTable(model, low, high, nodes): the static load is a node, the nodes are span /
    (nodes - 1) apart and cover [low, high] by less than a step beyond; between nodes the
    forces are the straight line between the two node models (each solved here with
    at_load, the interpolation written out); at a node exactly that node's model; outside
    the table the end node's values, flagged clamped (not at the ends themselves)."""
    from tire_traction.model.vehicle import LoadTable
    m = _wheel(kind)
    ws = m.si.load
    t = LoadTable(m, 0.4 * ws, 1.9 * ws, nodes=9)
    step = 1.5 * ws / 8
    assert t.step == pytest.approx(step, rel=1e-12) and t.static_load == ws
    assert ws in t.loads and t.loads[t.i0] == ws
    assert all(b - a == pytest.approx(step, rel=1e-9) for a, b in zip(t.loads, t.loads[1:]))
    assert t.low <= 0.4 * ws < t.low + step and t.high - step < 1.9 * ws <= t.high
    assert (t.low, t.high) == (t.loads[0], t.loads[-1])
    nodes = [m.at_load(w) for w in t.loads]
    for s in (0.0, 0.08, 0.3, 1.0):
        for i in range(len(t.loads) - 1):
            for lam in (0.0, 0.25, 0.5, 0.9):
                w = t.loads[i] + lam * (t.loads[i + 1] - t.loads[i])
                g0, m0 = nodes[i].forces_one(s)
                g1, m1 = nodes[i + 1].forces_one(s)
                gt_, mr_, cl = t.forces(s, w)
                assert cl is False
                assert gt_ == pytest.approx(g0 + lam * (g1 - g0), rel=1e-9, abs=1e-9)
                assert mr_ == pytest.approx(m0 + lam * (m1 - m0), rel=1e-9, abs=1e-9)
        assert t.forces(s, ws)[:2] == m.forces_one(s)
        lo, hi = nodes[0].forces_one(s), nodes[-1].forces_one(s)
        assert t.forces(s, t.low - 1.0) == (*lo, True)
        assert t.forces(s, t.high + 1.0) == (*hi, True)
        assert t.forces(s, t.low)[2] is False and t.forces(s, t.high)[2] is False
        assert t.forces(s, t.high)[:2] == pytest.approx(hi, rel=1e-12)
    assert [x.si.load for x in t.models] == list(t.loads)
    # max_error: the midpoints against full solves, recomputed here
    e = t.max_error(slips=(0.05, 0.2))
    ref = {'gross_n': 0.0, 'resistance_n': 0.0, 'net_n': 0.0, 'relative': 0.0}
    for a, b in zip(t.loads, t.loads[1:]):
        w = (a + b) / 2
        mm = m.at_load(w)
        for s in (0.05, 0.2):
            g, r, _ = t.forces(s, w)
            g0, r0 = mm.forces_one(s)
            ref['gross_n'] = max(ref['gross_n'], abs(g - g0))
            ref['resistance_n'] = max(ref['resistance_n'], abs(r - r0))
            ref['net_n'] = max(ref['net_n'], abs((g - r) - (g0 - r0)))
            ref['relative'] = max(ref['relative'],
                                  abs((g - r) - (g0 - r0)) / abs(mm.forces_one(1.0)[0]))
    for k, v in ref.items():
        assert e[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
    assert (e['nodes'], e['step_n']) == (len(t.loads), t.step)
    assert t.max_error() == t.max_error()                      # cached, the same


def test_load_table_lazy_builds_only_what_it_uses_and_agrees():
    from tire_traction.model.vehicle import LoadTable
    m = _wheel('brixius')
    ws = m.si.load
    eager = LoadTable(m, 0.5 * ws, 1.5 * ws, nodes=11)
    lazy = LoadTable(m, 0.5 * ws, 1.5 * ws, nodes=11, lazy=True)
    assert sum(x is not None for x in lazy._models) == 1         # the static node only
    # below the table first (its lowest node not built yet: built for it), then inside
    assert lazy.forces(0.2, 0.3 * ws) == eager.forces(0.2, 0.3 * ws)
    assert lazy.forces(0.2, 0.3 * ws)[2] is True
    for w in (0.62 * ws, 1.31 * ws, 2.0 * ws):
        assert lazy.forces(0.2, w) == eager.forces(0.2, w)
    assert 1 < sum(x is not None for x in lazy._models) <= 7
    assert [x.si.load for x in lazy.models] == [x.si.load for x in eager.models]


def test_load_table_one_node_and_a_table_reaching_no_load():
    from tire_traction.model.vehicle import LoadTable
    m = _wheel('brixius')
    ws = m.si.load
    one = LoadTable(m, ws, ws, nodes=9)                           # nothing to cover
    assert one.loads == (ws,) and one.step == 1.0
    assert one.forces(0.1, ws) == (*m.forces_one(0.1), False)
    assert one.forces(0.1, ws + 5.0) == (*m.forces_one(0.1), True)
    assert one.forces(0.1, ws - 5.0) == (*m.forces_one(0.1), True)
    assert LoadTable(m, 0.5 * ws, 1.5 * ws, nodes=1).loads == (ws,)
    e = one.max_error()                                           # no interval: no error
    assert (e['gross_n'], e['resistance_n'], e['net_n'], e['relative'], e['nodes'],
            e['step_n']) == (0.0, 0.0, 0.0, 0.0, 1, 0.0)
    with pytest.raises(ModelError, match='wheel load') as e:
        LoadTable(m, -0.5 * ws, ws, nodes=9)
    assert e.value.name == 'vehicle.hitch_height_m'
    # the lowest node, ws - 8 steps of 1.5 ws / 8: -0.5 ws
    assert f'reaches a wheel load {-0.5 * ws:g} N <= 0' in str(e.value)


def test_tractor_tables_cover_the_pull_range_and_flag_beyond():
    """Each axle's table covers the wheel loads of every pull in pull_range times the
    weight (rear gains, front loses P h / L per axle, over its wheels; the front floored at
    2 % of its static wheel load); a measured pull beyond the range is evaluated at the
    table's end and flagged clamped (evaluate_one's last element)."""
    p, v = params(**{'axle.front.driven': True})
    tm = build_tractor(p, v, 'brixius')
    k, w = 0.5 / 2.5, 45e3
    rear, front = tm.tables['rear'], tm.tables['front']
    assert rear.low <= (30e3 - 0.5 * w * k) / 2 and rear.high >= (30e3 + 1.0 * w * k) / 2
    assert rear.low > (30e3 - 0.5 * w * k) / 2 - rear.step
    assert front.high >= (15e3 + 0.5 * w * k) / 2
    assert front.low <= max((15e3 - 1.0 * w * k) / 2, 0.02 * 7.5e3)
    assert front.low > 0
    assert tm.evaluate_one(0.1, math.nan, 20e3)[10] is False
    assert tm.evaluate_one(0.1, math.nan, 1.2 * w)[10] is True          # beyond the range
    assert tm.evaluate_one(0.1, math.nan, -0.6 * w)[10] is True
    small = build_tractor(p, v, 'brixius', pull_range=(-0.1, 0.2))
    assert small.tables['rear'].high < rear.high
    assert small.evaluate_one(0.1, math.nan, 0.5 * w)[10] is True
    assert tm.nodes == 65 and tm.pull_range == (-0.5, 1.0)


def test_vehicle_checks_name_the_parameter():
    """Vehicle refuses what D497 cannot compute, naming the parameter: wheelbase <= 0 or
    not finite, hitch height < 0 or not finite, lead <= -1 or not finite, an undriven or
    wheel-less rear, an axle with wheels but no positive finite load; a front of no wheels
    may carry nothing (and then weighs nothing and is not driven)."""
    f, r = Axle(10e3, False, 2, R), Axle(20e3, True, 2, R)
    for kw, name in (({'wheelbase': 0.0}, 'vehicle.wheelbase_m'),
                     ({'wheelbase': -1.0}, 'vehicle.wheelbase_m'),
                     ({'wheelbase': math.inf}, 'vehicle.wheelbase_m'),
                     ({'hitch_height': -0.01}, 'vehicle.hitch_height_m'),
                     ({'hitch_height': math.nan}, 'vehicle.hitch_height_m'),
                     ({'front_lead': -1.0}, 'vehicle.front_lead'),
                     ({'front_lead': math.inf}, 'vehicle.front_lead'),
                     ({'rear': Axle(20e3, False, 2, R)}, 'axle.rear.driven'),
                     ({'rear': Axle(20e3, True, 0, R)}, 'axle.rear.driven'),
                     ({'rear': Axle(0.0, True, 2, R)}, 'axle.rear.static_load_kn'),
                     ({'front': Axle(math.nan, False, 2, R)}, 'axle.front.static_load_kn'),
                     ({'front': Axle(-5.0, True, 2, R)}, 'axle.front.static_load_kn')):
        args = dict(wheelbase=2.5, hitch_height=0.5, front_lead=0.0, front=f, rear=r)
        args.update(kw)
        with pytest.raises(ModelError) as e:
            Vehicle(**args)
        assert e.value.name == name, kw
    ok = Vehicle(2.5, 0.0, -0.99, f, r)
    assert ok.transfer_ratio == 0.0 and ok.weight == 30e3
    none = Vehicle(2.5, 0.5, 0.0, Axle(0.0, True, 0, R), r)
    assert none.weight == 20e3 and none.front_driven is False
    assert none.front.static_wheel_load == 0.0 and r.static_wheel_load == 10e3
    assert Vehicle(2.5, 0.5, 0.0, Axle(10e3, True, 2, R), r).front_driven is True
    assert none.axle('front') is none.front and none.axle('rear') is r


def test_with_parameters_is_a_fresh_tractor_of_those_parameters():
    """A tractor re-parametrised (calibration's path) predicts as one built from scratch with
    the new parameters, and as the hand computation on the new soil."""
    p, v = params(**{'axle.front.driven': True, 'vehicle.front_lead': 0.02})
    tm = build_tractor(p, v, 'brixius')
    p2 = dict(p, **{'soil.cone_index_kpa': 800.0})
    fresh = build_tractor(p2, v, 'brixius')
    again = tm.with_parameters(fresh.si['front'], fresh.si['rear'])
    assert again.kind == 'brixius' and again.nodes == tm.nodes and again.lazy == tm.lazy
    for s in (0.05, 0.2, 0.5):
        assert again.evaluate_one(s)[:9] == pytest.approx(fresh.evaluate_one(s)[:9],
                                                         rel=1e-12, abs=1e-9)
    global CI
    old, CI = CI, 800e3
    try:
        exp = hand_point(0.2, lead=0.02)
    finally:
        CI = old
    err = sum(2 * e['net_n'] for e in again.table_error().values())
    assert abs(again.evaluate_one(0.2)[0] - exp[0]) <= 1.5 * err + 1e-6
    assert abs(tm.evaluate_one(0.2)[0] - exp[0]) > 100.0          # the soil did change
    assert repr(tm) == ('TractorModel(brixius: L=2.5 m, h=0.5 m, lead=0.02, front 15 kN x2 '
                        'driven, rear 30 kN x2 driven)')


def test_tractive_efficiency_of_a_pull_just_above_zero():
    """TE is 0 only where the pull is not positive: at the slip where the predicted pull
    crosses zero (bisection), a pull of a fraction of a newton has its TE P / (n GT / (1 - s)),
    tiny but positive, as the hand rule."""
    p, v = params()
    tm = build_tractor(p, v, 'brixius')
    lo, hi = 0.0, 0.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if tm.evaluate_one(mid)[0] > 0.0 else (mid, hi)
    r = tm.evaluate_one(hi)
    assert 0.0 < r[0] < 1.0 and r[1] > 0.0
    gr = (r[5] / 2) + mr(REAR, r[6] / 2, hi)           # a rear wheel's GT at its load
    assert r[1] == pytest.approx((1 - hi) * r[0] / (2 * gr), rel=1e-3)
    assert tm.evaluate_one(lo)[1] == 0.0 and tm.evaluate_one(lo)[0] <= 0.0
