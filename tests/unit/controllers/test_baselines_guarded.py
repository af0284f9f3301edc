"""Both baselines keep the drivability constraint set through the one gate (issue 15): a
hill with a heavy car, where the thesis schedule's one-step lock-up broke it; the same
schedules without the gate are caught by the KPI check."""

from __future__ import annotations

import numpy as np
import pytest

from ptctrl.controllers import BaselineController
from ptctrl.cycles import load_cycle
from ptctrl.evaluation.kpi import closed_loop_kpis
from ptctrl.evaluation.runner import grade_rad, run_closed_loop

#: UDDS 160-260 s: a launch to 91 km/h and back to 50 (every gear, lock-up above 55 km/h).
SEGMENT = (160.0, 100.0)
HEAVY = {"vehicle.m": 1.2 * 1417.0}


@pytest.fixture(scope="module")
def hill():
    return load_cycle("udds").segment(*SEGMENT)


@pytest.mark.parametrize("controller", ["thesis", "production"])
def test_baselines_keep_the_constraints_uphill_heavy(controller, hill):
    """+8 % with +20 % mass (known to the controller): 0 violations of every kind, with
    shifts and a slip-controlled lock-up to check (thesis: 3 shifts, locked 63 % of the
    time; production: 9 shifts with kickdowns, locked 54 %)."""
    run = run_closed_loop(controller, hill, grade=grade_rad(8.0), params=HEAVY)
    k = run.kpis
    assert k.drivability_violations_total == 0, k.drivability_violations
    assert k.shifts >= 3
    lockup = run.run.result.mode("converter.lockup")
    assert np.mean(lockup == "locked") > 0.3
    assert (lockup == "slip_forward").sum() >= 2  # closed by slip control, not in a step
    assert k.locked_speed_margin_rpm >= 0.0  # never below the gear's floor
    assert k.pedal_overlap_fraction == 0.0


def test_unguarded_thesis_schedule_is_caught_uphill(hill):
    """The thesis schedules without the gate (``guard=None``: Table 3.3 as it was, the
    one-step lock-up) on the same hill: the KPI check counts the engagement that closes
    the slip faster than the slip-controlled limit (measured: 1)."""
    from ptctrl.plant.driveline import RoadLoad
    from ptctrl.powertrain import build_powertrain, default_parameters, standstill_state
    from ptctrl.sim import simulate_closed_loop

    values = default_parameters("mvem", HEAVY)
    road = RoadLoad.from_parameters(values)
    ctrl = BaselineController(hill, mass=road.m, road_load=(road.f0, road.f2), guard=None)
    plant = build_powertrain("mvem")
    grade = grade_rad(8.0)
    x0, modes = standstill_state(plant, values, grade=grade)
    run = simulate_closed_loop(
        plant,
        ctrl,
        hill.duration,
        params=values,
        dt=0.1,
        inputs={"vehicle.grade": grade, "vehicle.wind": 0.0},
        x0=x0,
        modes=modes,
    )
    k = closed_loop_kpis(run, hill, controller="thesis-unguarded", plant="mvem")
    assert k.drivability_violations["lockup_engagement"] >= 1
    assert k.drivability_violations_total > 0
