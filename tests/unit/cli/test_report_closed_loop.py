"""``ptctrl report closed-loop`` writes a self-contained comparison report."""

import json
import re

import pytest

from ptctrl.cli.main import main

pytestmark = pytest.mark.integration


def test_closed_loop_report_compares_controllers(tmp_path):
    out = tmp_path / "cl"
    code = main(
        [
            "report",
            "closed-loop",
            "--duration",
            "20",
            "--controllers",
            "baseline",
            "throttle-mpc",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    html = (out / "index.html").read_text()
    images = re.findall(r'<img src="([^"]+)"', html)
    assert len(images) == 2
    assert all(src.startswith("data:image/png;base64,") for src in images)
    kpis = json.loads((out / "kpis.json").read_text())
    assert set(kpis) == {"baseline", "throttle-mpc"}
    for row in kpis.values():
        assert row["speed_rms_error_kmh"] < 2.0
        assert row["step_ms_p99"] > 0.0


def test_closed_loop_report_adds_a_robustness_study(tmp_path):
    from ptctrl.study.control_robustness import RobustnessCase, run_robustness

    case = RobustnessCase("udds[15+5s]", "standard", "udds", 15.0, 5.0)
    study = tmp_path / "study"
    study.mkdir()
    result = run_robustness([case], ("thesis",))
    (study / "robustness.json").write_text(json.dumps(result.to_json()))
    out = tmp_path / "cl"
    args = ["report", "closed-loop", "--duration", "5", "--controllers", "production"]
    assert main([*args, "--robustness", str(study), "--out", str(out)]) == 0
    html = (out / "index.html").read_text()
    assert "Robustness suite (control-robustness study)" in html
    assert "<h2>Drivability</h2>" in html


def test_closed_loop_report_names_a_folder_without_a_study(tmp_path, capsys):
    code = main(
        ["report", "closed-loop", "--robustness", str(tmp_path), "--out", str(tmp_path / "o")]
    )
    assert code != 0
    err = capsys.readouterr().err
    assert f"--robustness {tmp_path}" in err
    assert "robustness.json" in err
    assert not (tmp_path / "o" / "index.html").exists()


def test_closed_loop_report_starts_where_the_trace_moves(tmp_path):
    """--start 250 (UDDS at 90 km/h): the car starts trimmed at the trace's speed, so the
    largest error over 5 s stays below 1 km/h (from a standstill it would be 90 km/h)."""
    out = tmp_path / "cl"
    args = ["report", "closed-loop", "--start", "250", "--duration", "5"]
    assert main([*args, "--controllers", "thesis", "--out", str(out)]) == 0
    kpis = json.loads((out / "kpis.json").read_text())["thesis"]
    assert kpis["cycle"] == "udds[250+5s]"
    assert kpis["speed_max_error_kmh"] < 1.0


def test_closed_loop_report_on_sensors_shows_the_estimates(tmp_path):
    """--sensors with a 3 % grade and a 20 % payload the controller is not told about:
    the report adds the estimator's errors (kpis.json and a table, counted from 30 s) and
    a figure of the estimates against the truth. Over UDDS 0-40 s the first launch
    (20 s) separates mass from grade; measured: grade RMS 0.23 %, mass 1.3 % off. Bounds:
    the issue's acceptance (0.5 % grade RMS, 5 % mass), which a 40 s run already meets."""
    out = tmp_path / "cl"
    args = ["report", "closed-loop", "--duration", "40", "--controllers", "production"]
    feedback = ["--sensors", "--road-grade", "3", "--mass-factor", "1.2"]
    assert main([*args, *feedback, "--out", str(out)]) == 0
    html = (out / "index.html").read_text()
    assert "<h2>Estimation on sensors</h2>" in html
    assert len(re.findall(r'<img src="data:image/png;base64,', html)) == 3
    kpis = json.loads((out / "kpis.json").read_text())["production"]
    assert kpis["feedback"] == "sensors"
    est = kpis["estimation"]
    assert est["settle_s"] == 30.0
    assert est["grade_rms_error_percent"] <= 0.5
    assert est["mass_max_error_percent"] <= 5.0
