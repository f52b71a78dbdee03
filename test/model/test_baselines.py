"""The empirical baselines (Brixius 1987 / ASAE D497, Wismer & Luth 1974) against hand-computed
values, their interface, and their wiring into build_models / model.kind / the model report."""
import dataclasses
import json
import math

import numpy as np
import pytest

from tire_traction.config import PARAMETERS, build_model, build_models, defaults, to_si, validate
from tire_traction.errors import ModelError
from tire_traction.model import (KIND_CHOICES, MODEL_KINDS, SEMI_EMPIRICAL_KINDS,
                                 TractionModel)
from tire_traction.model.baselines import WISMER_LUTH, BrixiusModel, WismerLuthModel
from tire_traction.model.rolling import D497_BIAS_PLY

W = 11750.0  # N, table 1


@pytest.fixture(scope="module")
def brix():
    return BrixiusModel(to_si(defaults()))


@pytest.fixture(scope="module")
def wl():
    return WismerLuthModel(to_si(defaults()))


def test_coefficients_as_published():
    # D497_BIAS_PLY also holds the eq. (14) / (15) constants (1/Bn, 5 delta/h, 3 b/d)
    assert dataclasses.asdict(D497_BIAS_PLY) == {
        "gt_max": 0.88, "gt_bn": 0.1, "gt_slip": 7.5, "gt_offset": 0.04,
        "mr_bn": 1.0, "mr_offset": 0.04, "mr_slip": 0.5, "bn_deflection": 5.0, "bn_aspect": 3.0}
    assert dataclasses.asdict(WISMER_LUTH) == {"gt_max": 0.75, "gt_cn": 0.3, "rr_cn": 1.2,
                                               "rr_offset": 0.04}


def test_brixius_numeric_is_eq15(brix):
    # (970 kPa * 0.370 m * 1.58 m / 11.75 kN) (1 + 5*0.02/0.307) / (1 + 3*0.370/1.58)
    assert brix.wheel_numeric == pytest.approx(37.58, abs=0.005)
    assert brix.contact is None and brix.name == "brixius"


def test_brixius_at_bn_37_58_slip_0_2(brix):
    # by hand: e^-3.75797 = 0.023329, 1 - e^-1.5 = 0.776870
    # GT/W = 0.88 * 0.976671 * 0.776870 + 0.04 = 0.707697
    # MR/W = 1/37.5797 + 0.04 + 0.5*0.2/sqrt(37.5797) = 0.026610 + 0.04 + 0.016313 = 0.082923
    assert brix.gross_traction(0.2) == pytest.approx(0.707697 * W, rel=2e-5)
    assert brix.rolling_resistance(0.2) == pytest.approx(0.082923 * W, rel=2e-5)
    assert brix.net_traction(0.2) == pytest.approx((0.707697 - 0.082923) * W, rel=2e-5)
    assert brix.efficiency(0.2) == pytest.approx((1 - 0.082923 / 0.707697) * 0.8, rel=2e-5)


@pytest.mark.parametrize("s", [0.0, 0.06, 0.14, 0.29, 0.5])
def test_brixius_formula_at_slips(brix, s):
    bn = 37.57971822236353
    gt = 0.88 * (1 - math.exp(-0.1 * bn)) * (1 - math.exp(-7.5 * s)) + 0.04
    mr = 1 / bn + 0.04 + 0.5 * s / math.sqrt(bn)
    assert brix.gross_traction(s) == pytest.approx(gt * W, rel=1e-12)
    assert brix.rolling_resistance(s) == pytest.approx(mr * W, rel=1e-12)
    assert brix.net_traction(s) == pytest.approx((gt - mr) * W, rel=1e-12, abs=1e-9)
    eta = (1 - s) * (gt - mr) / gt if gt > mr else 0.0
    assert brix.efficiency(s) == pytest.approx(eta, rel=1e-12, abs=1e-15)


def test_brixius_rolling_resistance_is_the_models_eq14(brix):
    tm = TractionModel(to_si(defaults()))
    s = np.linspace(0, 0.4, 9)
    np.testing.assert_allclose(brix.rolling_resistance(s), tm.rolling_resistance(s), rtol=1e-14)
    assert brix.wheel_numeric == pytest.approx(tm.wheel_numeric, rel=1e-14)


def test_wismer_luth_at_its_cn(wl):
    # Cn = 970 kPa * 0.370 m * 1.58 m / 11.75 kN = 48.2606
    assert wl.wheel_numeric == pytest.approx(48.2606, abs=1e-4)
    # s = 0.2: 0.3*Cn*s = 2.895636, e^- = 0.055270 -> GT/W = 0.75 * 0.944730 = 0.708548
    # RR/W = 1.2/48.2606 + 0.04 = 0.064865
    assert wl.gross_traction(0.2) == pytest.approx(0.708548 * W, rel=2e-5)
    assert wl.rolling_resistance(0.2) == pytest.approx(0.064865 * W, rel=2e-5)
    assert wl.net_traction(0.2) == pytest.approx((0.708548 - 0.064865) * W, rel=2e-5)
    assert wl.contact is None and wl.name == "wismer_luth"


@pytest.mark.parametrize("s", [0.0, 0.06, 0.2, 0.29, 1.0])
def test_wismer_luth_formula_at_slips(wl, s):
    cn = 970e3 * 0.370 * 1.58 / W
    pull = 0.75 * (1 - math.exp(-0.3 * cn * s)) - (1.2 / cn + 0.04)
    assert wl.net_traction(s) == pytest.approx(pull * W, rel=1e-12)
    assert wl.rolling_resistance(s) == pytest.approx((1.2 / cn + 0.04) * W, rel=1e-12)


@pytest.mark.parametrize("cls", [BrixiusModel, WismerLuthModel])
def test_scalar_and_array(cls):
    m = cls(to_si(defaults()))
    for f in (m.gross_traction, m.rolling_resistance, m.net_traction, m.efficiency):
        assert isinstance(f(0.2), float)
        a = f(np.array([0.1, 0.2, 0.3]))
        assert isinstance(a, np.ndarray) and a.shape == (3,)
        assert a[1] == pytest.approx(f(0.2), rel=1e-14)
        assert f(np.zeros((2, 3))).shape == (2, 3)
    c = m.curve([0.0, 0.1, 0.2])
    np.testing.assert_allclose(c.net_traction, c.gross_traction - c.rolling_resistance)
    np.testing.assert_allclose(c.efficiency, m.efficiency(np.array([0.0, 0.1, 0.2])))
    assert c.rolling_resistance.shape == (3,)


@pytest.mark.parametrize("cls", [BrixiusModel, WismerLuthModel])
@pytest.mark.parametrize("ci", [150.0, 970.0, 4000.0])
def test_efficiency_in_unit_interval(cls, ci):
    p = defaults()
    p["soil.cone_index_kpa"] = ci
    m = cls(to_si(p))
    s = np.linspace(0, 1, 401)
    eta = m.efficiency(s)
    assert np.all(np.isfinite(eta)) and np.all(eta >= 0) and np.all(eta < 1)
    assert m.efficiency(0.0) == 0.0            # no net pull at zero slip
    assert m.efficiency(1.0) == 0.0            # (1 - s) = 0


def test_bn_width_follows_model_bn_width():
    p = defaults()
    p["model.bn_width"] = "contact"
    assert WismerLuthModel(to_si(p)).wheel_numeric == pytest.approx(
        970e3 * 0.300 * 1.58 / W)
    assert BrixiusModel(to_si(p)).wheel_numeric == pytest.approx(
        TractionModel(to_si(p)).wheel_numeric)


def test_build_models_with_baselines():
    assert SEMI_EMPIRICAL_KINDS == ("constant", "elliptic")
    assert MODEL_KINDS == ("constant", "elliptic", "brixius", "wismer_luth")
    models = build_models(defaults(), kinds=MODEL_KINDS)
    assert list(models) == list(MODEL_KINDS)
    assert isinstance(models["brixius"], BrixiusModel)
    assert isinstance(models["wismer_luth"], WismerLuthModel)
    assert isinstance(models["elliptic"], TractionModel)
    assert list(build_models(defaults())) == ["constant", "elliptic"]   # default unchanged
    with pytest.raises(ModelError):
        build_models(defaults(), kinds=("bekker",))


def test_model_kind_parameter():
    spec = PARAMETERS["model.kind"]
    assert spec.default == "semi_empirical"
    # model.kind also names a deformation model directly (constant / elliptic)
    assert spec.choices == KIND_CHOICES == ("semi_empirical", "constant", "elliptic", "brixius",
                                            "wismer_luth")
    for k in ("constant", "elliptic", "brixius", "wismer_luth"):
        assert build_model(validate({"model.kind": k})).name == k
    for d in ("constant", "elliptic"):
        p = validate({"model.kind": "semi_empirical", "model.deformation": d})
        assert build_model(p).name == d               # model.deformation picks the tyre model
    assert build_model(defaults()).name == "elliptic"
    assert build_model(defaults(), "brixius").name == "brixius"
    assert build_model(defaults(), "semi_empirical").name == "elliptic"


def test_model_report_all_models(tmp_path, capsys):
    from tire_traction.cli.model import main
    out = tmp_path / "m.json"
    rc = main(["--models", "constant,elliptic,brixius,wismer_luth", "--slip-step", "0.1",
               "--slip-max", "0.3", "--json", str(out), "--csv", str(tmp_path / "m.csv"),
               "--pressure-csv", str(tmp_path / "p.csv")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "Table 4 item" in text and "brixius F_t" in text and "wismer_luth F_t" in text
    assert "Bn = 37.58" in text and "Cn = 48.26" in text
    doc = json.loads(out.read_text())
    assert set(doc["models"]) == set(MODEL_KINDS)
    assert "contact_length_m" not in doc["models"]["brixius"]
    row = doc["models"]["brixius"]["curve"][2]
    assert row["slip"] == pytest.approx(0.2)
    assert row["net_traction_n"] == pytest.approx(7341.08, abs=0.05)
    # baselines only: no table 4
    assert main(["--models", "wismer_luth", "--quiet"]) == 0
    assert "Table 4 item" not in capsys.readouterr().out
    assert main(["--models", "bekker"]) == 2


def test_replay_scores_all_four_models(tmp_path):
    """tire-traction replay bags/plowing_u650 --models all: one table 5 with four columns."""
    import json
    from pathlib import Path

    from tire_traction.cli import replay
    bag = Path(__file__).resolve().parents[2] / "bags" / "plowing_u650"
    out = tmp_path / "four.json"
    assert replay.main([str(bag), "--models", "constant,elliptic,brixius,wismer_luth",
                        "--json", str(out), "--plot", str(tmp_path / "four.png"),
                        "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert list(doc["metrics"]) == ["constant", "elliptic", "brixius", "wismer_luth"]
    assert doc["metrics"]["brixius"]["mad_n"] == pytest.approx(2851, abs=1)
    assert doc["metrics"]["wismer_luth"]["mad_n"] == pytest.approx(3204, abs=1)
    assert (tmp_path / "four.png").stat().st_size > 10_000
