"""``tire-traction calibrate BAG --online``: the report, the JSON of the issue, the plot, the
output checks and the identify.* parameters of a params file."""
import json
import math
from pathlib import Path

import pytest

from tire_traction.cli.calibrate import main

BAG = Path(__file__).resolve().parents[2] / "bags" / "plowing_u650"
pytestmark = pytest.mark.skipif(not BAG.exists(), reason="bundled bag missing")
NAMES = ("soil.cohesion_kpa", "soil.shear_modulus_m")


def test_online_report_json_and_plot_of_the_bundled_run(tmp_path, capsys):
    out, png = tmp_path / "online.json", tmp_path / "online.png"
    assert main([str(BAG), "--online", "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "online identification of soil.cohesion_kpa, soil.shear_modulus_m" in text
    assert "inside the offline 95 % interval from pass 6 on" in text
    assert "optimal slip" in text and "determined from 9 pass(es)" in text
    doc = json.loads(out.read_text())
    # the keys and shapes
    assert set(doc) >= {"final", "optimal_slip", "history"}
    assert set(doc["final"]) == set(NAMES)
    for n in NAMES:
        f = doc["final"][n]
        assert set(f) == {"value", "ci95", "determined"} and f["determined"] is True
        lo, hi = f["ci95"]
        assert lo < f["value"] < hi
        off = doc["offline"][n]
        assert off["ci95"][0] <= f["value"] <= off["ci95"][1]     # inside the offline fit's
    assert doc["inside_offline_from_pass"] == 6
    assert [h["pass"] for h in doc["history"]] == list(range(1, 10))
    for h in doc["history"]:
        assert set(h) == {"t_s", "pass", "values", "ci95", "determined", "passes_used"}
        assert set(h["values"]) == set(h["ci95"]) == set(NAMES)
        # determined exactly when the entry has intervals; passes used grow with the passes
        assert h["determined"] == (h["ci95"][NAMES[0]][0] is not None)
        assert 0 <= h["passes_used"] <= h["pass"]
    assert not doc["history"][0]["determined"] and doc["history"][-1]["determined"]
    assert doc["history"][-1]["passes_used"] == 9
    t = [h["t_s"] for h in doc["history"]]
    assert all(b > a for a, b in zip(t, t[1:])) and 0 < t[0] < t[-1] < 13 * 60
    assert doc["history"][0]["ci95"][NAMES[0]] == [None, None]   # one pass: undetermined
    assert doc["history"][0]["values"][NAMES[0]] == 25.0         # the prior kept
    o = doc["optimal_slip"]
    assert o["soil"] == "identified" and 0.12 < o["slip"] < 0.16 and 0.6 < o["efficiency"] < 0.7
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_existing_outputs_are_refused_without_force(tmp_path, capsys):
    out = tmp_path / "o.json"
    out.write_text("{}")
    assert main([str(BAG), "--online", "--json", str(out)]) == 2
    assert "--json" in capsys.readouterr().err and out.read_text() == "{}"
    assert main([str(BAG), "--online", "--json", str(out), "--force"]) == 0
    assert "final" in json.loads(out.read_text())
    assert main([str(BAG), "--online", "--json", str(out), "--plot", str(out),
                 "--force"]) == 2
    assert "different files" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["--plot", "x.png"], "go with --online"),
    (["--online", "--fit", "soil.bogus"], "soil.bogus"),
    (["--online", "--fit", "model.kind"], "is a choice"),
    (["--online", "--out", "p.yaml"], "--out is not used with --online"),
    (["--online", "--window", "5"], "argument --window: '5' is not a finite number in [60, "
                                    "604800] s"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, words, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([str(BAG), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert words in err[-1] and err[-1].startswith("tire-traction calibrate: error:")


def test_missing_bag_exits_2(tmp_path, capsys):
    assert main([str(tmp_path / "nothing"), "--online"]) == 2
    assert "nothing" in capsys.readouterr().err


def test_identify_parameters_of_a_params_file_and_the_window_option(tmp_path):
    params = tmp_path / "node.yaml"
    params.write_text("/**:\n  ros__parameters:\n    identify:\n      window_s: 300.0\n"
                      "      enabled: true\n    use_sim_time: false\n")
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    assert main([str(BAG), "--online", "--params", str(params), "--json", str(a)]) == 0
    assert main([str(BAG), "--online", "--json", str(b)]) == 0
    assert main([str(BAG), "--online", "--params", str(params), "--window", "1800",
                 "--json", str(c)]) == 0
    da, db, dc = (json.loads(p.read_text()) for p in (a, b, c))
    assert da["window_s"] == 300.0 and db["window_s"] == dc["window_s"] == 1800.0
    # 300 s hold the last 4 passes (~73 s each): another estimate than the whole run's
    assert da["final"] != db["final"] and dc["final"] == db["final"]
    v = da["final"][NAMES[0]]["value"]
    assert math.isfinite(v)


def test_fit_names_select_what_is_identified(tmp_path):
    out = tmp_path / "ci.json"
    assert main([str(BAG), "--online", "--model", "brixius", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert list(doc["final"]) == ["soil.cone_index_kpa"] and doc["model"] == "brixius"
    assert doc["final"]["soil.cone_index_kpa"]["determined"]
