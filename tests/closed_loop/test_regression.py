"""Closed-loop regression against the golden KPIs (tests/closed_loop/golden/*.json).

Regenerate on purpose with ``python -m ptctrl.evaluation.goldens --regenerate`` from the
repository root (or ``--golden-dir tests/closed_loop/golden``; it prints the diff).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ptctrl.evaluation.goldens import (
    SCENARIOS,
    compare,
    golden_record,
    load_golden,
    run_scenario,
)

#: The goldens next to this file: the package reads goldens only from the folder it is given.
GOLDEN = Path(__file__).resolve().parent / "golden"


pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def runs():
    return {}


def _run(runs, name):
    if name not in runs:
        runs[name] = run_scenario(SCENARIOS[name])
    return runs[name]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_matches_golden(runs, name):
    run = _run(runs, name)
    failures = compare(golden_record(SCENARIOS[name], run)["kpis"], load_golden(name, GOLDEN))
    assert not failures, "\n".join(failures)


def test_golden_files_are_small_json_with_tolerances():
    for name in SCENARIOS:
        golden = load_golden(name, GOLDEN)
        assert set(golden["kpis"]) == set(golden["tolerances"])
        assert all({"abs", "rel"} <= set(t) for t in golden["tolerances"].values())


@pytest.mark.slow
def test_goldens_fail_when_a_weight_changes():
    scenario = SCENARIOS["hill5_throttle_mpc"]
    run = run_scenario(scenario, options={"weights": {"speed": 0.5, "terminal_speed": 0.5}})
    failures = compare(golden_record(scenario, run)["kpis"], load_golden(scenario.name, GOLDEN))
    assert failures, "a 8x smaller speed weight went unnoticed by the golden comparison"


@pytest.mark.slow
def test_goldens_fail_when_a_plant_parameter_changes():
    scenario = SCENARIOS["hill5_throttle_mpc"]
    run = run_scenario(scenario, params={"vehicle.m": 1417.0 * 1.1})
    failures = compare(golden_record(scenario, run)["kpis"], load_golden(scenario.name, GOLDEN))
    assert failures, "a 10% heavier vehicle went unnoticed by the golden comparison"


def test_throttle_mpc_tracks_better_than_the_baseline(runs):
    mpc = _run(runs, "udds60_throttle_mpc").kpis
    base = _run(runs, "udds60_baseline").kpis
    assert mpc.fallbacks == 0
    assert mpc.speed_rms_error_kmh < base.speed_rms_error_kmh
    assert mpc.jerk_rms_m_s3 < base.jerk_rms_m_s3
