"""``ptctrl closed-loop --start S``: a start where the trace moves runs from the trimmed
state (issue 15); the JSON and the text summary carry the violations and the actuation
and timing KPIs."""

from __future__ import annotations

import json

from ptctrl.cli.main import main


def test_start_in_motion_json(capsys):
    """UDDS from 200 s (68 km/h) for 5 s: from the trimmed state the error stays below
    1 km/h (from a standstill it would be 68 km/h at once)."""
    code = main(
        ["closed-loop", "--cycle", "udds", "--start", "200", "--duration", "5",
         "--controller", "production", "--json"]
    )  # fmt: skip
    out, _ = capsys.readouterr()
    assert code == 0
    summary = json.loads(out)
    assert summary["speed_max_error_kmh"] < 1.0
    assert summary["distance_km"] > 0.09  # 5 s at ~68 km/h
    assert summary["drivability_violations_total"] == 0
    assert set(summary["drivability_violations"]) >= {"lugging", "dwell", "lockup_engagement"}
    assert summary["step_cpu_ms"]["p99"] >= 0.0
    assert summary["pedal_overlap_fraction"] == 0.0
    assert summary["infeasible_time_s"] == 0.0


def test_text_summary_names_the_new_figures(capsys):
    code = main(
        ["closed-loop", "--cycle", "udds", "--start", "200", "--duration", "3",
         "--controller", "thesis"]
    )  # fmt: skip
    out, _ = capsys.readouterr()
    assert code == 0
    for key in ("drivability_violations", "step_cpu_ms", "infeasible_time_s"):
        assert f"{key}:" in out


def test_start_in_motion_on_the_multicycle_plant_is_one_line(capsys):
    code = main(
        ["closed-loop", "--cycle", "udds", "--start", "200", "--duration", "3",
         "--plant", "multicycle"]
    )  # fmt: skip
    _, err = capsys.readouterr()
    assert code == 1
    assert err.strip().count("\n") == 0
    assert "mean-value plant only" in err
