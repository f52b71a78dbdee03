"""The contact solve: quadrature accuracy, super ellipse, solver robustness."""
import math

import numpy as np
import pytest
from scipy import integrate

from tire_traction.config import defaults, to_si
from tire_traction.model import TractionModel
from tire_traction.model.contact import (arc_geometry, pressure_distribution, soil_reaction,
                                         super_ellipse_area, super_ellipse_width)


def test_super_ellipse_area_k35():
    # Gamma(1+1/k)^2 / Gamma(1+2/k) = 0.90897 for k = 3.5
    assert super_ellipse_area(1.0, 1.0, 3.5) == pytest.approx(0.90897, abs=1e-5)
    assert super_ellipse_area(2.0, 1.0, 2.0) == pytest.approx(math.pi / 2)
    x = np.linspace(-0.5, 0.5, 200001)
    w = super_ellipse_width(x, 1.0, 1.0, 3.5)
    assert np.trapezoid(w, x) == pytest.approx(0.90897, abs=1e-4)


def test_soil_reaction_gauss_legendre_matches_adaptive_quad():
    si = to_si(defaults())
    m = TractionModel(si, "elliptic")
    c = m.contact
    beta, rd, lw = c.beta, c.arc_radius, c.contact_width

    def f(phi):
        x = rd * math.sin(phi - beta)
        u = min(abs(2 * x / c.contact_length), 1.0)
        b = lw * (1 - u ** 3.5) ** (1 / 3.5)
        z = rd * (math.cos(beta - phi) - math.cos(beta)) * 100
        return si.k * max(z, 0) ** si.n * b * rd * math.cos(beta - phi)

    ref = integrate.quad(f, 0, 2 * beta, limit=400, epsabs=0, epsrel=1e-10)[0]
    assert soil_reaction(beta, rd, lw, si) == pytest.approx(ref, rel=1e-6)


def test_balance_holds_at_the_solution():
    si = to_si(defaults())
    for kind in ("constant", "elliptic"):
        c = TractionModel(si, kind).contact
        assert c.soil_reaction == pytest.approx(si.volume_stiffness * c.volume_change, rel=1e-8)


def test_arc_geometry_below_minimum_angle_is_nan():
    beta, rd = arc_geometry(0.01, 0.79, 0.02)
    assert math.isnan(beta) and math.isnan(rd)


def test_pressure_distribution_lug_and_band():
    p = defaults()
    p.update({"tyre.lug_height_m": 0.01})
    si = to_si(p)
    c = TractionModel(si, "elliptic").contact
    d = pressure_distribution(c, si, nx=31, ny=11)
    assert d["lug_pressure"].shape == (31, 11)
    assert d["lug_pressure"].max() == pytest.approx(c.peak_pressure, rel=1e-3)
    assert np.all(d["band_pressure"] <= d["lug_pressure"])
    assert 0 < d["mean_band_pressure"] < d["mean_lug_pressure"] < c.peak_pressure
    assert d["lug_pressure"][0, 0] == 0.0   # corner outside the super ellipse


@pytest.mark.parametrize("override", [
    {"tyre.load_kn": 1.0}, {"tyre.load_kn": 60.0}, {"soil.k": 5.0}, {"soil.k": 800.0},
    {"soil.n": 0.5}, {"tyre.deflection_m": 0.001}, {"tyre.deflection_m": 0.2},
    {"tyre.super_ellipse_exponent": 2.0}, {"tyre.super_ellipse_exponent": 10.0},
])
def test_solver_over_a_wide_range(override):
    p = defaults()
    p.update(override)
    for kind in ("constant", "elliptic"):
        m = TractionModel(to_si(p), kind)
        c = m.contact
        assert 0 < c.beta < c.alpha < math.pi / 2
        assert c.arc_radius > 0.79 and c.area > 0
        s = np.linspace(0, 1, 11)
        assert np.all(np.isfinite(m.net_traction(s)))
        assert np.all((m.efficiency(s) >= 0) & (m.efficiency(s) < 1))


def test_scalar_in_scalar_out_and_vectorised():
    m = TractionModel(to_si(defaults()))
    assert isinstance(m.net_traction(0.2), float)
    arr = m.net_traction(np.array([0.1, 0.2]))
    assert arr.shape == (2,) and arr[1] == pytest.approx(m.net_traction(0.2))
    curve = m.curve(np.linspace(0, 0.5, 6))
    assert np.allclose(curve.net_traction, curve.gross_traction - curve.rolling_resistance)
    assert curve.efficiency[0] == 0.0


def test_patch_integral_shear_below_mid_patch():
    p = defaults()
    mid = TractionModel(to_si(p))
    p["model.shear"] = "patch_integral"
    integ = TractionModel(to_si(p))
    s = np.linspace(0.05, 0.5, 10)
    # Jensen: the mean of a concave function is below the function of the mean
    assert np.all(integ.gross_traction(s) < mid.gross_traction(s))
    # tends to tau_max * A at full slip for both
    assert integ.gross_traction(1.0) < integ.contact.tau_max * integ.contact.area


def _patch_integral_gross(m, slips):
    """Eq. (13) averaged over the patch, written out independently of the model: Janosi-
    Hanamoto shear at j = s x (x from the leading edge) over the super ellipse of eq. (2)
    (width b(x) = l_w (1 - |2x/l_c|^k)^(1/k), x from the centre), by adaptive quadrature:
    F_t = tau_max A * int b(x) (1 - exp(-s (x + l_c/2) / K)) dx / int b(x) dx."""
    c, si = m.contact, m.si
    ll, w, k, K = c.contact_length, c.contact_width, si.super_ellipse_exponent, si.shear_modulus

    def b(x):
        return w * (1.0 - abs(2.0 * x / ll) ** k) ** (1.0 / k)

    def quad(f):
        return integrate.quad(f, -ll / 2, ll / 2, epsabs=0.0, epsrel=1e-11, limit=200)[0]
    area = quad(b)
    def sheared(s):
        return quad(lambda x: b(x) * -math.expm1(-s * (x + ll / 2) / K))
    return np.array([c.tau_max * c.area * sheared(s) / area for s in np.atleast_1d(slips)])


@pytest.mark.parametrize("deformation", ["constant", "elliptic"])
def test_patch_integral_shear_equals_the_integral_written_out(deformation):
    p = defaults()
    p.update({"model.shear": "patch_integral", "model.deformation": deformation})
    m = TractionModel(to_si(p))
    s = np.array([0.0, 0.01, 0.06, 0.14, 0.29, 0.5, 1.0])
    ref = _patch_integral_gross(m, s)
    # the model's 12-point Gauss-Legendre rule is within 3e-4 of the adaptive quadrature
    # (measured; the width's square-root-like ends limit it)
    np.testing.assert_allclose(m.gross_traction(s), ref, rtol=5e-4, atol=1e-9)
    # and differs from the mid-patch reading by far more than that at working slips
    mid = TractionModel(to_si({**p, "model.shear": "mid_patch"}))
    assert np.all(np.abs(mid.gross_traction(s[2:5]) / ref[2:5] - 1) > 5e-3)


@pytest.mark.parametrize("shear", ["mid_patch", "patch_integral"])
def test_fast_paths_equal_the_equations(shear):
    """The fused hot path (predict, predict_one) equals eqs. 13, 14, 16 written out."""
    from tire_traction.model.rolling import rolling_resistance
    from tire_traction.model.soil import janosi_hanamoto
    p = defaults()
    p["model.shear"] = shear
    m = TractionModel(to_si(p))
    s = np.r_[np.linspace(0, 1, 101), [-0.5, 2.0, np.inf, -np.inf]]
    sc = np.clip(s, 0, 1)
    c = m.contact
    if shear == "mid_patch":
        ft = janosi_hanamoto(c.tau_max * c.area, sc * c.contact_length / 2, m.si.shear_modulus)
    else:
        ft = _patch_integral_gross(m, sc)        # eq. 13 over the patch, written out
    rr = rolling_resistance(m.si.load, m.wheel_numeric, sc)
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = np.where(ft > rr, (1 - sc) * (1 - rr / ft), 0.0)
    net, eff = m.predict(s)
    # patch integral: the model's quadrature against adaptive quadrature (see above)
    rtol = 1e-12 if shear == "mid_patch" else 5e-4
    assert np.allclose(net, ft - rr, rtol=rtol,
                       atol=1e-9 if shear == "mid_patch" else 5e-4 * float(np.max(ft)))
    assert np.allclose(eff, eta, rtol=rtol, atol=1e-12 if shear == "mid_patch" else 5e-4)
    assert np.allclose(m.net_traction(s), net, rtol=1e-12) and np.allclose(m.efficiency(s), eff)
    assert np.allclose(m.gross_traction(s), ft, rtol=rtol) and \
        np.allclose(m.rolling_resistance(s), rr)
    for x, n_ref, e_ref in zip(s, net, eff):
        n1, e1 = m.predict_one(float(x))
        assert n1 == pytest.approx(n_ref, rel=1e-12, abs=1e-9)
        assert e1 == pytest.approx(e_ref, rel=1e-12, abs=1e-12)


def test_nan_slip_in_nan_out():
    m = TractionModel(to_si(defaults()))
    assert all(math.isnan(v) for v in m.predict_one(math.nan))
    net, eff = m.predict(np.array([math.nan, 0.2]))
    assert math.isnan(net[0]) and math.isnan(eff[0]) and np.isfinite(net[1])
    assert math.isnan(m.efficiency(math.nan)) and math.isnan(m.net_traction(math.nan))
