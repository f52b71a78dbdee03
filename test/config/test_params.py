"""The parameter contract: ranges, clear errors, ROS 2 params YAML."""
import math

import pytest

from tire_traction.config import (NODE_PARAMETERS, PARAMETERS, ParameterError, build_model,
                                  defaults, load_params_file, to_si, validate)
from tire_traction.errors import ModelError


def test_defaults_are_valid_and_complete():
    p = validate(defaults())
    assert set(p) == set(PARAMETERS)
    for spec in PARAMETERS.values():
        assert spec.description and (spec.unit or spec.type == "string" or spec.unit == "-")


@pytest.mark.parametrize("name,value,fragment", [
    ("soil.n", 0.0, "soil.n"),
    ("soil.n", -1.0, "(0, 5]"),
    ("soil.k", -5.0, "soil.k"),
    ("soil.friction_angle_deg", 90.0, "(0, 90)"),
    ("soil.friction_angle_deg", 0.0, "soil.friction_angle_deg"),
    ("tyre.load_kn", math.nan, "finite"),
    ("tyre.load_kn", math.inf, "finite"),
    ("tyre.deflection_m", 0.307, "tyre.section_height_m"),
    ("tyre.deflection_m", 0.5, "less than"),
    ("model.deformation", "round", "constant"),
    ("soil.k", "fifty", "must be a number"),
    ("soil.k", True, "must be a number"),
])
def test_impossible_values_rejected_with_name_and_range(name, value, fragment):
    p = defaults()
    p[name] = value
    with pytest.raises(ParameterError) as err:
        validate(p)
    assert fragment in str(err.value)
    assert err.value.name is not None
    assert "\n" not in str(err.value)


def test_unknown_parameter_suggests_the_close_name():
    with pytest.raises(ParameterError, match="did you mean soil.cohesion_kpa"):
        validate({"soil.cohesion": 25})


def test_si_conversion_once():
    si = to_si(defaults())
    assert si.load == 11750.0 and si.cohesion == 25000.0 and si.k == 55000.0
    assert si.r0 == 0.79 and si.sinkage_scale == 100.0
    assert si.friction_angle == pytest.approx(math.radians(32))
    assert si.volume_stiffness == 27.0e6


def test_no_geometry_solution_is_a_model_error():
    p = defaults()
    p["model.sinkage_unit"] = "m"   # eq. (3) literally: the soil never carries the tyre
    with pytest.raises(ModelError, match="no contact geometry"):
        build_model(p)


def test_params_yaml_nested_and_dotted(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    soil:\n      k: 60.0\n      n: 1.1\n"
                 "    tyre.load_kn: 12.0\n    model:\n      deformation: constant\n")
    got = load_params_file(f)
    assert got == {"soil.k": 60.0, "soil.n": 1.1, "tyre.load_kn": 12.0,
                   "model.deformation": "constant"}


def test_params_yaml_node_section_wins(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    soil.k: 60.0\n"
                 "tire_traction_estimator:\n  ros__parameters:\n    soil.k: 70.0\n")
    assert load_params_file(f, "tire_traction_estimator")["soil.k"] == 70.0


def test_params_yaml_unknown_name_gives_line(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    soil:\n      k: 60.0\n      cohesion: 3\n")
    with pytest.raises(ParameterError, match=r"line 5: unknown parameter 'soil.cohesion'"):
        load_params_file(f)


def test_params_yaml_malformed_gives_line(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    soil.k: [60.0\n    soil.n: 1\n")
    with pytest.raises(ParameterError, match=r"line \d+: malformed YAML"):
        load_params_file(f)


def test_params_yaml_without_ros_section(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("soil.k: 3\n")
    with pytest.raises(ParameterError, match="no '/\\*\\*' section"):
        load_params_file(f)


def test_params_yaml_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="cannot read params file"):
        load_params_file(tmp_path / "nope.yaml")


def test_example_config_loads():
    from pathlib import Path
    cfg = Path(__file__).resolve().parents[2] / "config" / "u650_sandy_loam.yaml"
    if not cfg.exists():
        pytest.skip("config/u650_sandy_loam.yaml not present")
    # the node-only names are the ROS-free table of tire_traction.config (no rclpy needed)
    got = load_params_file(cfg, "tire_traction_estimator", known=NODE_PARAMETERS)
    validate({k: v for k, v in got.items() if k in PARAMETERS})
