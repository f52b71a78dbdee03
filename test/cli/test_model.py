"""`tire-traction model`: the report, the JSON schema of the model issue, the CSV sweep."""
import csv
import json
import subprocess
import sys

import pytest

from tire_traction.cli import main as cli
from tire_traction.cli import model as model_report

KEYS = {"contact_length_m", "contact_width_m", "contact_area_m2", "deflection_m", "sinkage_m",
        "arc_radius_m", "centre_angle_deg", "tau_max_kpa", "rolling_resistance_n",
        "wheel_numeric", "curve"}
CURVE_KEYS = {"slip", "gross_traction_n", "rolling_resistance_n", "net_traction_n", "efficiency"}


def test_json_schema_both_models(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert model_report.main(["--json", str(out), "--slip-step", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "Table 4 item" in text and "Slip sweep" in text
    doc = json.loads(out.read_text())
    assert set(doc["models"]) == {"constant", "elliptic"}
    for kind, m in doc["models"].items():
        assert KEYS <= set(m), kind
        assert len(m["curve"]) == 11 and set(m["curve"][0]) == CURVE_KEYS
        row = m["curve"][4]                                     # slip 0.20, SI units
        assert row["slip"] == pytest.approx(0.2)
        assert row["net_traction_n"] == pytest.approx(
            row["gross_traction_n"] - row["rolling_resistance_n"])
        assert 1000 < row["net_traction_n"] < 10000           # N, not kN
    assert doc["models"]["elliptic"]["contact_width_m"] == pytest.approx(0.3192, abs=1e-4)


def test_one_deformation_and_csv(tmp_path):
    f = tmp_path / "sweep.csv"
    assert model_report.main(["--deformation", "constant", "--csv", str(f), "--quiet"]) == 0
    rows = list(csv.DictReader(f.open()))
    assert {r["model"] for r in rows} == {"constant"} and len(rows) == 51
    assert float(rows[20]["slip"]) == pytest.approx(0.2)


@pytest.mark.parametrize("argv", [["--set", "soil.n=0"], ["--set", "soil.friction_angle_deg=90"],
                                  ["--set", "tyre.deflection_m=0.4"], ["--slip-step", "0"],
                                  ["--set", "model.sinkage_unit=m"]])
def test_bad_input_exit_2_one_line(argv, capsys):
    assert model_report.main(argv + ["--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tire-traction model: error:")


def test_cli_dispatch_and_console_entry():
    assert cli.main(["--help"]) == 0
    assert cli.main(["no-such-subcommand"]) == 2
    proc = subprocess.run([sys.executable, "-m", "tire_traction.cli", "model", "--quiet"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "0.5326" in proc.stdout
