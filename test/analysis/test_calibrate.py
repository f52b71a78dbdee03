"""Calibration: recovery on synthetic runs, ill-posed fits reported as such, the CLI on the
bundled bag."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tire_traction.analysis.calibration import CalibrationPoint, calibrate, parameter_bounds
from tire_traction.cli.calibrate import main
from tire_traction.config import PARAMETERS, build_models, defaults, load_params_file, validate

BAG = Path(__file__).resolve().parents[2] / "bags" / "plowing_u650"
SLIPS = np.array([0.06, 0.09, 0.14, 0.17, 0.18, 0.20, 0.25, 0.26, 0.29])   # table 2


def synthetic(model, truth, standard_error_n=100.0, seed=0, slips=SLIPS):
    """Points generated from known parameters plus Gaussian noise of known SE."""
    p = defaults()
    p.update(truth)
    m = build_models(p, (model,))[model]
    rng = np.random.default_rng(seed)
    f = np.asarray(m.net_traction(slips)) + rng.normal(0.0, standard_error_n, slips.size)
    return [CalibrationPoint(float(s), float(v), standard_error_n, 9) for s, v in zip(slips, f)]


def test_recovers_known_soil_within_intervals():
    truth = {"soil.cohesion_kpa": 32.0, "soil.shear_modulus_m": 0.035}
    covered = {k: 0 for k in truth}
    for seed in range(5):
        res = calibrate(synthetic("elliptic", truth, seed=seed), defaults(), "elliptic",
                        list(truth), cross_validate=False)
        assert not res.ill_posed, res.warnings
        assert res.dof == 7 and res.t_quantile == pytest.approx(2.3646, abs=1e-3)
        for k, v in truth.items():
            fp = res.parameters[k]
            assert fp.determined and math.isfinite(fp.stderr) and fp.stderr > 0
            assert fp.ci_low < fp.value < fp.ci_high
            covered[k] += fp.ci_low <= v <= fp.ci_high
        assert res.after["rmssd"] < res.before["rmssd"]
    # 95 % intervals: at least 4 of 5 seeds cover the truth
    assert all(c >= 4 for c in covered.values()), covered


def test_recovery_result_contents():
    truth = {"soil.cohesion_kpa": 32.0, "soil.shear_modulus_m": 0.035}
    pts = synthetic("elliptic", truth, seed=1)
    res = calibrate(pts, defaults(), "elliptic", list(truth))
    assert res.params["soil.cohesion_kpa"] == res.parameters["soil.cohesion_kpa"].value
    validate(res.params)
    assert res.predicted_cv is not None and res.predicted_cv.shape == (9,)
    assert set(res.cross_validated) == {"r2", "pw95ci_percent", "mad_n", "rmsd_n", "msad",
                                        "rmssd"}
    # out of sample is worse than in sample
    assert res.cross_validated["rmssd"] >= res.after["rmssd"]
    assert res.s2 == pytest.approx(res.chi2 / 7)
    assert res.covariance.shape == (2, 2)
    assert "well-posed" in res.summary()


def test_recovers_cone_index_for_a_baseline():
    pts = synthetic("brixius", {"soil.cone_index_kpa": 450.0}, seed=3)
    res = calibrate(pts, defaults(), "brixius", ["soil.cone_index_kpa"], cross_validate=False)
    fp = res.parameters["soil.cone_index_kpa"]
    assert not res.ill_posed
    assert fp.ci_low <= 450.0 <= fp.ci_high
    assert fp.ci_high - fp.ci_low < 100.0


def test_too_few_passes_is_ill_posed():
    pts = synthetic("elliptic", {"soil.cohesion_kpa": 30.0}, slips=np.array([0.1, 0.2]))
    res = calibrate(pts, defaults(), "elliptic", ["soil.cohesion_kpa", "soil.shear_modulus_m"])
    assert res.ill_posed
    assert any("2 pass(es) for 2 parameter(s)" in w for w in res.warnings)
    assert all(math.isnan(fp.stderr) for fp in res.parameters.values())
    assert res.predicted_cv is None and res.cross_validated is None
    assert "ILL-POSED" in res.summary()


def test_parameter_without_influence_is_ill_posed():
    # the Brixius model does not use the Janosi-Hanamoto modulus K at all
    pts = synthetic("brixius", {"soil.cone_index_kpa": 600.0})
    res = calibrate(pts, defaults(), "brixius", ["soil.cone_index_kpa", "soil.shear_modulus_m"],
                    cross_validate=False)
    assert res.ill_posed
    k = res.parameters["soil.shear_modulus_m"]
    assert not k.determined and math.isnan(k.stderr)
    assert any("soil.shear_modulus_m has no influence" in w for w in res.warnings)
    ci = res.parameters["soil.cone_index_kpa"]
    assert ci.determined and ci.ci_low <= 600.0 <= ci.ci_high


def test_collinear_parameters_are_ill_posed():
    # c and phi enter the semi-empirical model only through tau_max
    pts = synthetic("elliptic", {"soil.cohesion_kpa": 30.0})
    res = calibrate(pts, defaults(), "elliptic",
                    ["soil.cohesion_kpa", "soil.friction_angle_deg", "soil.shear_modulus_m"],
                    cross_validate=False)
    assert res.ill_posed
    assert any("collinear" in w and "soil.cohesion_kpa" in w and "soil.friction_angle_deg" in w
               for w in res.warnings)
    assert not res.parameters["soil.cohesion_kpa"].determined
    assert not res.parameters["soil.friction_angle_deg"].determined
    assert res.parameters["soil.shear_modulus_m"].determined


def test_value_at_bound_is_ill_posed():
    lo, hi = parameter_bounds("soil.cone_index_kpa")
    pts = synthetic("brixius", {"soil.cone_index_kpa": 3 * hi})
    res = calibrate(pts, defaults(), "brixius", ["soil.cone_index_kpa"], cross_validate=False)
    assert res.ill_posed and res.parameters["soil.cone_index_kpa"].at_bound
    assert res.parameters["soil.cone_index_kpa"].value == pytest.approx(hi, rel=1e-6)
    assert any("upper bound" in w for w in res.warnings)


def test_bounds_inside_parameter_ranges():
    for name in ("soil.k", "soil.n", "soil.cohesion_kpa", "soil.friction_angle_deg",
                 "soil.shear_modulus_m", "soil.cone_index_kpa", "tyre.load_kn"):
        lo, hi = parameter_bounds(name)
        validate({name: lo}), validate({name: hi})
        assert lo < PARAMETERS[name].default < hi
    with pytest.raises(ValueError):
        parameter_bounds("model.deformation")
    with pytest.raises(ValueError):
        parameter_bounds("soil.nope")


needs_bag = pytest.mark.skipif(not (BAG / "metadata.yaml").exists(), reason="no bundled bag")


@needs_bag
def test_cli_on_bundled_bag_writes_params_the_node_takes(tmp_path, capsys):
    out = tmp_path / "fitted.yaml"
    assert main([str(BAG), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "soil.cohesion_kpa" in text and "leave-one-out" in text
    loaded = load_params_file(out)
    p = validate(loaded)
    assert p["model.kind"] == "semi_empirical" and p["model.deformation"] == "elliptic"
    assert 0 < p["soil.cohesion_kpa"] < 150 and 0.002 < p["soil.shear_modulus_m"] < 0.3
    raw = yaml.safe_load(out.read_text())["/**"]["ros__parameters"]
    for name, spec in PARAMETERS.items():         # ROS types: every double is a YAML float
        group, key = name.split(".", 1)
        assert type(raw[group][key]) is spec.py_type, name
    # existing --out: exit 2 unless --force
    assert main([str(BAG), "--out", str(out), "--no-cv"]) == 2
    assert "exists" in capsys.readouterr().err
    assert main([str(BAG), "--out", str(out), "--force", "--no-cv", "--model", "brixius"]) == 0
    assert validate(load_params_file(out))["model.kind"] == "brixius"


@needs_bag
def test_cli_reports_ill_posed_and_bad_input(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    rc = main([str(BAG), "--no-cv", "--out", str(out), "--fit",
               "soil.cohesion_kpa,soil.friction_angle_deg,soil.shear_modulus_m"])
    assert rc == 0
    cap = capsys.readouterr()
    assert "ILL-POSED" in cap.out and "collinear" in cap.err
    assert "ILL-POSED" in out.read_text()
    validate(load_params_file(out))
    assert main([str(BAG), "--fit", "soil.bogus"]) == 2
    assert main([str(tmp_path / "missing_bag")]) == 2
