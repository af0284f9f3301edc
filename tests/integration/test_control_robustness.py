"""The control-robustness study: its table against the KPIs, aborted runs, the suite.

The fast tests run two 20 s cases with the two baselines (a few seconds); the full suite
and its acceptance points (issue 15) are in the slow selection.
"""

import json
import math

import numpy as np
import pytest

from ptctrl.evaluation.registry import CONTROLLERS as REGISTRY
from ptctrl.study.control_robustness import (
    COLUMNS,
    CONTROLLERS,
    OVERLAP_LIMIT,
    RobustnessCase,
    RobustnessResult,
    beyond_acceleration_trace,
    run_robustness,
    suite,
)

pytestmark = pytest.mark.integration

CASES = (
    RobustnessCase("udds[15+20s]", "standard", "udds", 15.0, 20.0),
    RobustnessCase("grade+4%", "grade", "udds", 15.0, 20.0, grade_pct=4.0, mass_factor=1.2),
    RobustnessCase("udds@250s", "mid-start", "udds", 250.0, 10.0),
)


@pytest.fixture(scope="module")
def small():
    """Three short cases × thesis and production, with the runs kept aside."""
    runs = {}

    def keep(case, controller, row, run):
        runs[(case.name, controller)] = (case, run)

    result = run_robustness(CASES, ("thesis", "production"), on_run=keep)
    return result, runs


def test_table_has_every_column_and_a_row_per_case_and_controller(small):
    result, _ = small
    df = result.to_dataframe()
    assert tuple(df.columns) == COLUMNS
    assert len(df) == 6
    assert set(zip(df["case"], df["controller"], strict=True)) == {
        (c.name, n) for c in CASES for n in ("thesis", "production")
    }
    assert not df["aborted"].any()


def test_rows_are_the_kpis_and_the_ratios_say_what_they_compare(small):
    result, runs = small
    for (case, controller), (spec, run) in runs.items():
        row = result.row(case, controller)
        k = run.kpis
        assert row["fuel_g"] == k.fuel_g
        assert row["speed_rms_error_kmh"] == k.speed_rms_error_kmh
        assert row["shifts"] == k.shifts
        assert row["jerk_rms_m_s3"] == k.jerk_rms_m_s3
        assert row["violations_total"] == k.drivability_violations_total
        for kind, n in k.drivability_violations.items():
            assert row[f"viol_{kind}"] == n
        trace = spec.cycle()
        assert row["distance_error_pct"] == pytest.approx(
            100.0 * (1e3 * k.distance_km / trace.distance - 1.0), rel=1e-12
        )
        assert row["grade_pct"] == spec.grade_pct
        assert row["mass_factor"] == spec.mass_factor
        prod = runs[(case, "production")][1].kpis.fuel_g
        thesis = runs[(case, "thesis")][1].kpis.fuel_g
        assert row["fuel_vs_production_pct"] == pytest.approx(100.0 * (k.fuel_g / prod - 1.0))
        assert row["fuel_vs_thesis_pct"] == pytest.approx(100.0 * (k.fuel_g / thesis - 1.0))
        t, v = run.run.result.t, run.run.result["vehicle.v"]
        first = t <= 2.0
        error = 3.6 * np.abs(trace.speed_at(t[first]) - v[first])
        assert row["start_error_kmh"] == pytest.approx(error.max(), rel=1e-12)
    # a reference against itself is 0 exactly
    assert result.row("grade+4%", "production")["fuel_vs_production_pct"] == 0.0
    assert result.row("grade+4%", "thesis")["fuel_vs_thesis_pct"] == 0.0


def test_the_case_data_reaches_the_plant(small):
    """Uphill with 20 % more mass takes more fuel than the flat segment (same trace)."""
    result, _ = small
    for c in ("thesis", "production"):
        flat, hill = result.row("udds[15+20s]", c), result.row("grade+4%", c)
        assert hill["fuel_g"] > 1.2 * flat["fuel_g"], c


def test_a_mid_cycle_start_begins_on_the_trace(small):
    """From UDDS 250 s (90 km/h) the car starts trimmed at the trace's speed: within
    1 km/h over the first 2 s (issue 15), where a standstill start is 90 km/h behind."""
    result, runs = small
    for c in ("thesis", "production"):
        row = result.row("udds@250s", c)
        assert row["start_error_kmh"] < 1.0, c
        assert row["trace"] == "udds[250+10s]"
        assert runs[("udds@250s", c)][1].run.result["vehicle.v"][0] * 3.6 > 85.0


def test_an_exception_is_an_aborted_row_and_the_study_goes_on(monkeypatch):
    def broken(ctx):
        raise RuntimeError("no feasible gear sequence (test)")

    monkeypatch.setitem(REGISTRY, "broken", broken)
    case = RobustnessCase("udds[15+5s]", "standard", "udds", 15.0, 5.0)
    result = run_robustness([case], ("broken", "thesis"))
    aborted = result.row(case.name, "broken")
    assert aborted["aborted"]
    assert "no feasible gear sequence" in aborted["error"]
    assert math.isnan(aborted["fuel_g"])
    assert not result.row(case.name, "thesis")["aborted"]
    a = result.acceptance()
    assert a["aborted_runs"] == 1
    assert not a["no_aborted_run"]
    assert list(a["aborted"]) == [f"{case.name}/broken"]
    assert any("1 aborted" in line for line in result.findings())


def test_ctrl_c_stops_the_study_even_when_a_solver_turns_it_into_a_failure(monkeypatch):
    """A Ctrl-C that a solver ate and reported as a failed run is not an aborted run: the
    study stops with KeyboardInterrupt (as 'ptctrl' then exits 130)."""
    import os
    import signal

    from ptctrl.progress import interruptible

    def eats_ctrl_c(ctx):
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:  # what CasADi does: a failed solve instead
            raise RuntimeError("User_Requested_Stop") from None
        raise AssertionError("no SIGINT")

    monkeypatch.setitem(REGISTRY, "eats-ctrl-c", eats_ctrl_c)
    case = RobustnessCase("udds[15+5s]", "standard", "udds", 15.0, 5.0)
    seen = []
    with pytest.raises(KeyboardInterrupt), interruptible():
        run_robustness([case], ("eats-ctrl-c", "thesis"), on_run=lambda *a: seen.append(a))
    assert seen == []  # stopped at the first run, nothing recorded


def test_the_result_round_trips_through_its_files(small, tmp_path):
    result, _ = small
    (tmp_path / "robustness.json").write_text(json.dumps(result.to_json()))
    back = RobustnessResult.load(tmp_path)
    assert back.controllers == result.controllers
    assert back.cases == result.cases
    for a, b in zip(back.rows, result.rows, strict=True):
        assert a.keys() == b.keys()
        for key, value in b.items():
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(a[key]), key
            else:
                assert a[key] == value, key
    md = result.markdown()
    assert "fuel vs production [%]" in md
    assert "lockup_engagement" in md
    csv_text = result.write_csv(tmp_path / "r.csv").read_text().splitlines()
    assert csv_text[0].split(",") == list(COLUMNS)
    assert len(csv_text) == 7


def test_the_dp_saturates_on_a_trace_beyond_the_car_instead_of_aborting():
    """Issue 15: 'no feasible gear sequence' ended the DP's runs on such a trace; now the
    run completes, falls behind (infeasible time) and keeps every constraint."""
    case = RobustnessCase("beyond", "beyond-acceleration", "beyond-acceleration-short")
    row = run_robustness([case], ("dp",)).row("beyond", "dp")
    assert not row["aborted"], row["error"]
    assert row["infeasible_time_s"] > 2.0
    assert row["violations_total"] == 0
    assert row["distance_error_pct"] < -5.0  # it could not follow: behind the trace


def test_beyond_acceleration_trace_asks_more_than_the_car_gives():
    trace = beyond_acceleration_trace()
    accel = trace.acceleration_at(2.5, window=1.0)
    assert accel == pytest.approx(100 / 3.6 / 5.0)  # 5.6 m/s²
    assert trace.speed_kmh[-1] == 0.0


def test_suites_cover_every_kind_of_case():
    kinds = {"standard", "beyond-acceleration", "grade", "mass", "mid-start"}
    for quick in (True, False):
        cases = suite(quick)
        assert {c.kind for c in cases} == kinds
        assert len({c.name for c in cases}) == len(cases)
    full = suite()
    assert {c.grade_pct for c in full if c.kind == "grade"} == {0.0, 4.0, -4.0, 8.0, -8.0}
    assert {c.mass_factor for c in full if c.kind == "mass"} == {0.8, 1.2}
    standard = [c for c in full if c.kind == "standard"]
    assert {c.trace for c in standard} == {"udds", "hwfet", "wltc", "nedc"}
    assert all(c.start_s == 0.0 and c.duration_s is None for c in standard)
    for c in full:
        if c.kind == "mid-start":
            assert c.cycle().speed[0] > 20.0, c.name  # the trace is moving at the start


@pytest.mark.slow
def test_full_suite_acceptance(tmp_path):
    """Issue 15's suite acceptance: no aborted run, no drivability violation for any
    controller, throttle·brake overlap ≤ 0.1 % of the samples, no reversal within the
    dwell (about 10 min of CPU time)."""
    from ptctrl.study import run_study

    output = run_study("control-robustness", tmp_path, progress=lambda _m: None)
    result = RobustnessResult.load(tmp_path)
    assert set(result.controllers) == set(CONTROLLERS)
    a = output.summary["acceptance"]
    assert a["aborted_runs"] == 0, a["aborted"]
    assert a["violations_by_controller"] == dict.fromkeys(CONTROLLERS, 0)
    assert a["overlap_max"] <= OVERLAP_LIMIT
    assert a["reversals_total"] == 0
    assert (tmp_path / "index.html").is_file()
