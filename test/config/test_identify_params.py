"""The identify.* / advice.* parameter contract: defaults, SI conversion, validation with
one-line errors, params files, the node table."""
import math

import pytest

from tire_traction.config import (IDENTIFY_PARAMETERS, AdviceSettings,
                                  IdentifySettings, identify_defaults,
                                  identify_parameters_from_file, identify_settings,
                                  model_parameters_from_file)
from tire_traction.errors import ParameterError


def test_defaults_are_the_documented_ones_and_convert_to_si():
    ident, advice = identify_settings({})
    assert ident == IdentifySettings()
    assert advice == AdviceSettings()
    assert ident.enabled is False and ident.apply is False and ident.parameters == ()
    assert ident.window_s == 1800.0 and ident.slip_errors is True
    assert ident.min_slip_step == pytest.approx(0.02)          # 2 % -> 0.02
    assert advice.slip_high_margin == pytest.approx(0.05)      # 5 points -> 0.05
    d = identify_defaults()
    assert d["identify.parameters"] == [] and d["advice.enabled"] is False
    assert set(d) == set(IDENTIFY_PARAMETERS)


def test_percent_names_are_converted_once():
    ident, advice = identify_settings({"identify.min_slip_step_pct": 3.5,
                                       "advice.slip_high_margin_pct": 8.0,
                                       "advice.slip_low_margin_pct": 2.0})
    assert ident.min_slip_step == pytest.approx(0.035)
    assert advice.slip_high_margin == pytest.approx(0.08)
    assert advice.slip_low_margin == pytest.approx(0.02)


def test_parameter_list_accepts_sequences_and_comma_strings():
    a, _ = identify_settings({"identify.parameters": ["soil.cohesion_kpa",
                                                      "soil.shear_modulus_m"]})
    b, _ = identify_settings({"identify.parameters": "soil.cohesion_kpa, soil.shear_modulus_m"})
    assert a.parameters == b.parameters == ("soil.cohesion_kpa", "soil.shear_modulus_m")


@pytest.mark.parametrize("changes, words", [
    ({"identify.window_s": 10.0}, "identify.window_s = 10 is out of range"),
    ({"identify.window_s": math.nan}, "identify.window_s"),
    ({"identify.window_s": "long"}, "must be a number"),
    ({"identify.enabled": 1}, "must be true or false"),
    ({"identify.parameters": ["soil.cohesion"]}, "did you mean soil.cohesion_kpa"),
    ({"identify.parameters": ["model.kind"]}, "is a choice"),
    ({"identify.parameters": ["soil.n", "soil.n"]}, "listed twice"),
    ({"identify.parameters": [3]}, "list of parameter names"),
    ({"advice.slip_high_margin_pct": -1.0}, "out of range"),
    ({"identify.outlier_threshold": 101.0}, "out of range"),
])
def test_bad_values_raise_one_line_errors_naming_the_parameter(changes, words):
    with pytest.raises(ParameterError) as ei:
        identify_settings(changes)
    msg = str(ei.value)
    assert words in msg and "\n" not in msg
    assert ei.value.args[0] == msg


def test_specs_are_live_numbers_in_range_and_empty_lists():
    for spec in IDENTIFY_PARAMETERS.values():
        assert spec.description and spec.live and spec.choices == ()
        if spec.type == "double":
            assert spec.min_value <= spec.default <= spec.max_value and spec.unit
        if spec.type == "string_array":
            assert spec.default_value() == []      # a ROS string array, empty by default


def test_params_file_with_identify_values_is_accepted_by_every_reader(tmp_path):
    f = tmp_path / "node.yaml"
    f.write_text("/**:\n  ros__parameters:\n    identify:\n      enabled: true\n"
                 "      window_s: 900.0\n      parameters: [soil.cone_index_kpa]\n"
                 "    advice.slip_high_margin_pct: 7.0\n    soil:\n      k: 60.0\n"
                 "    use_sim_time: false\n")
    got = identify_parameters_from_file(f)
    assert got == {"identify.enabled": True, "identify.window_s": 900.0,
                   "identify.parameters": ["soil.cone_index_kpa"],
                   "advice.slip_high_margin_pct": 7.0}
    ident, advice = identify_settings(got)
    assert ident.window_s == 900.0 and ident.parameters == ("soil.cone_index_kpa",)
    assert advice.slip_high_margin == pytest.approx(0.07)
    # the model readers skip them instead of refusing the file
    assert model_parameters_from_file(f) == {"soil.k": 60.0}
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    identify.windows_s: 900.0\n")
    with pytest.raises(ParameterError, match="line 3.*identify.window_s"):
        identify_parameters_from_file(bad)
