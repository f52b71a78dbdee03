"""The model registry (kinds, families, build) and the interface every model kind shares:
kind / family, with_parameters and at_load (equal to a fresh build), forces_one."""
import math

import numpy as np
import pytest

from tire_traction.config import defaults, to_si
from tire_traction.errors import ModelError
from tire_traction.model import (BASELINE_KINDS, KIND_CHOICES, KINDS, MODEL_KINDS,
                                 SEMI_EMPIRICAL_KINDS, build, build_all, resolve_kind)

SLIP = np.linspace(0.0, 1.0, 21)


def test_kinds_and_families():
    assert MODEL_KINDS == tuple(KINDS) == SEMI_EMPIRICAL_KINDS + BASELINE_KINDS
    assert SEMI_EMPIRICAL_KINDS == ("constant", "elliptic")
    assert BASELINE_KINDS == ("brixius", "wismer_luth")
    assert KIND_CHOICES == ("semi_empirical",) + MODEL_KINDS
    assert resolve_kind("semi_empirical", "constant") == "constant"
    assert resolve_kind("brixius", "constant") == "brixius"
    with pytest.raises(ModelError, match="unknown model 'bekker'") as ei:
        resolve_kind("bekker", "elliptic")
    assert ei.value.name == "model.kind"
    si = to_si(defaults())
    models = build_all(si, MODEL_KINDS)
    assert list(models) == list(MODEL_KINDS)
    for k, m in models.items():
        assert m.kind == m.name == k
        assert m.family == KINDS[k].family == ("semi_empirical" if k in SEMI_EMPIRICAL_KINDS
                                               else "baseline")
        assert (m.contact is None) == (k in BASELINE_KINDS)
    assert build(si, "semi_empirical").kind == si.deformation == "elliptic"
    assert list(build_all(si)) == list(SEMI_EMPIRICAL_KINDS)


@pytest.mark.parametrize("balance", ["volume", "load"])
@pytest.mark.parametrize("kind", MODEL_KINDS)
@pytest.mark.parametrize("change", [dict(cohesion=30e3), dict(friction_angle=0.5),
                                    dict(shear_modulus=0.03), dict(cone_index=500e3),
                                    dict(load=9000.0), dict(k=60e3), dict(deflection=0.025)])
def test_with_parameters_equals_a_fresh_build(kind, balance, change):
    p = defaults()
    p["model.balance"] = balance
    si = to_si(p)
    m = build(si, kind)
    si2 = si.replace(**change)
    a, b = m.with_parameters(si2), build(si2, kind)
    assert a.kind == kind and a.si == b.si
    np.testing.assert_allclose(a.net_traction(SLIP), b.net_traction(SLIP), rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(a.efficiency(SLIP), b.efficiency(SLIP), rtol=1e-12, atol=1e-12)
    if m.contact is not None:
        assert a.contact.tau_max == pytest.approx(b.contact.tau_max, rel=1e-12)
        assert a.contact.mean_pressure == pytest.approx(b.contact.mean_pressure, rel=1e-12)
    if "load" in change:
        c = m.at_load(change["load"])
        np.testing.assert_allclose(c.net_traction(SLIP), b.net_traction(SLIP), rtol=1e-12,
                                   atol=1e-6)


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_forces_one(kind):
    m = build(to_si(defaults()), kind)
    for s in (0.0, 0.06, 0.2, 1.0, -0.5, 2.0, math.inf):
        ft, rr = m.forces_one(s)
        assert isinstance(ft, float) and isinstance(rr, float)
        assert ft == pytest.approx(m.gross_traction(s), rel=1e-12)
        assert rr == pytest.approx(m.rolling_resistance(s), rel=1e-12)
        assert ft - rr == pytest.approx(m.net_traction(s), rel=1e-9, abs=1e-6)
    assert all(math.isnan(v) for v in m.forces_one(math.nan))


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_nan_slip_rule_every_kind(kind):
    """NaN slip gives NaN in every quantity of every kind (model.curves), never a number."""
    m = build(to_si(defaults()), kind)
    for f in (m.gross_traction, m.rolling_resistance, m.net_traction, m.efficiency):
        assert math.isnan(f(math.nan)), f.__name__
        out = f(np.array([math.nan, 0.2]))
        assert math.isnan(out[0]) and math.isfinite(out[1]), f.__name__
    c = m.curve(np.array([math.nan, 0.2]))
    for name in ("gross_traction", "rolling_resistance", "net_traction", "efficiency"):
        v = getattr(c, name)
        assert math.isnan(v[0]) and math.isfinite(v[1]), name
    assert all(math.isnan(v) for v in m.predict_one(math.nan))
