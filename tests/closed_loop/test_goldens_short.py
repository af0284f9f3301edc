"""Fast representatives of the slow golden-sensitivity tests of ``test_regression.py``.

Those rerun the 5 % hill start of the throttle MPC with a smaller speed weight and with a
heavier car; each new MPC problem is compiled first (about half a minute on an empty
cache), so they run in the slow selection. Here: the comparison itself flags every KPI
moved beyond its tolerance, and the baseline's hill start (no MPC to compile) notices the
heavier car end to end.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ptctrl.evaluation.goldens import SCENARIOS, compare, golden_record, load_golden, run_scenario
from ptctrl.powertrain import default_parameters

GOLDEN = Path(__file__).resolve().parent / "golden"

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_compare_flags_each_kpi_beyond_its_tolerance(name):
    golden = load_golden(name, GOLDEN)
    assert compare(golden["kpis"], golden) == []
    for key, tol in golden["tolerances"].items():
        want = float(golden["kpis"][key])
        bound = max(tol["abs"], tol["rel"] * abs(want))
        # within the tolerance passes; beyond it (any change, for exact counts) fails
        if bound > 0:
            assert compare({**golden["kpis"], key: want + 0.5 * bound}, golden) == []
        step = 2 * bound if bound > 0 else 1.0
        failures = compare({**golden["kpis"], key: want + step}, golden)
        assert len(failures) == 1, (key, failures)
        assert failures[0].startswith(key)


def test_baseline_golden_fails_when_a_plant_parameter_changes():
    scenario = SCENARIOS["hill5_baseline"]
    heavier = {"vehicle.m": default_parameters()["vehicle.m"] * 1.1}
    run = run_scenario(scenario, params=heavier)
    failures = compare(golden_record(scenario, run)["kpis"], load_golden(scenario.name, GOLDEN))
    assert failures, "a 10% heavier vehicle went unnoticed by the baseline's golden"
