"""The drivability constraint set and its checker (issue 15): hand-made trajectories with
known violations, the shipped values, and a controller built without the constraints
caught by the closed-loop KPIs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ptctrl.controllers import BaselineController, LockupSchedule, ShiftSchedule
from ptctrl.controllers.drivability import (
    VIOLATION_KINDS,
    DrivabilityConstraints,
    DrivabilityTrace,
    check_drivability,
)
from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.errors import ParameterError
from ptctrl.units import rad_s_to_rpm, rpm_to_rad_s

DT = 0.1


def trace(n: int, *, gear="3", lockup="open", rpm=2000.0, phase="engaged", slip_rpm=0.0):
    """A trajectory of ``n`` samples with constant signals (arrays changed by the tests)."""
    w = np.full(n, rpm_to_rad_s(rpm))
    return dict(
        t=np.arange(n) * DT,
        gear=np.full(n, gear, dtype=object),
        lockup=np.full(n, lockup, dtype=object),
        engine_speed=w,
        phase=np.full(n, phase, dtype=object),
        turbine_speed=w - rpm_to_rad_s(slip_rpm),
    )


def check(signals, constraints=None):
    return check_drivability(DrivabilityTrace(**signals), constraints)


def test_shipped_constraints_are_the_documented_values():
    c = DrivabilityConstraints.default()
    assert [round(rad_s_to_rpm(w)) for w in c.w_locked_min] == [1300, 1300, 1200, 1200]
    assert round(rad_s_to_rpm(c.w_upshift_min)) == 900
    assert round(rad_s_to_rpm(c.w_downshift_max)) == 5500
    assert (c.min_dwell_s, c.max_shifts_per_window, c.shift_rate_window_s) == (1.0, 12, 60.0)
    assert c.lockup_slip_rate_max == 250.0
    # well above idle (the MPC's and the DP's lock-up floor today)
    assert min(c.w_locked_min) > rpm_to_rad_s(1100)


def test_overrides_and_bad_values():
    c = DrivabilityConstraints.from_parameters(
        {"drivability.min_dwell": 2.0, "vehicle.m": 1500.0}  # other paths are ignored
    )
    assert c.min_dwell_s == 2.0
    with pytest.raises(ParameterError, match=r"unknown key 'drivability\.min_dwel'"):
        DrivabilityConstraints.from_parameters({"drivability.min_dwel": 2.0})
    with pytest.raises(ParameterError, match="below the lower bound"):
        DrivabilityConstraints.from_parameters({"drivability.min_dwell": -1.0})


def test_clean_trajectory_has_no_violation():
    s = trace(100)
    s["lockup"][20:] = "locked"
    report = check(s)
    assert report.ok
    assert report.total == 0
    assert set(report.counts) == set(VIOLATION_KINDS)


def test_lugging_episodes_per_gear():
    s = trace(100, gear="4", lockup="locked", rpm=1500.0)
    s["engine_speed"][10:20] = rpm_to_rad_s(800.0)  # episode 1
    s["engine_speed"][40:45] = rpm_to_rad_s(1150.0)  # episode 2: below 1200 in 4th
    s["lockup"][60:] = "open"
    s["engine_speed"][70:80] = rpm_to_rad_s(800.0)  # converter open: allowed
    report = check(s)
    assert report.counts["lugging"] == 2
    assert report.times["lugging"] == pytest.approx((1.0, 4.0))
    # in 2nd the floor is 1300 rpm: 1250 rpm locked is lugging there, not in 4th
    s = trace(10, gear="2", lockup="locked", rpm=1250.0)
    assert check(s).counts["lugging"] == 1
    s["gear"][:] = "4"
    assert check(s).counts["lugging"] == 0


def test_dwell_reversal_and_shift_speeds():
    s = trace(100, gear="2")
    s["gear"][10:] = "3"  # upshift at 1.0 s
    s["gear"][15:] = "2"  # downshift at 1.5 s: within the dwell, reverses the upshift
    s["gear"][40:] = "3"  # upshift at 4.0 s ...
    s["engine_speed"][40] = rpm_to_rad_s(850.0)  # ... landing below 900 rpm
    s["gear"][45:] = "4"  # 4.5 s: within the dwell, same direction (no reversal)
    s["gear"][70:] = "2"  # 7.0 s: kickdown 4 -> 2 ...
    s["engine_speed"][70] = rpm_to_rad_s(5800.0)  # ... above 5500 rpm
    report = check(s)
    assert report.counts["dwell"] == 2
    assert report.times["dwell"] == pytest.approx((1.5, 4.5))
    assert report.counts["reversal"] == 1
    assert report.times["reversal"] == pytest.approx((1.5,))
    assert report.counts["upshift_speed"] == 1
    assert report.times["upshift_speed"] == pytest.approx((4.0,))
    assert report.counts["downshift_speed"] == 1
    assert report.times["downshift_speed"] == pytest.approx((7.0,))


def test_shift_speed_is_taken_when_the_shift_ends():
    s = trace(20, gear="1")
    s["gear"][5:] = "2"
    s["phase"][5:8] = "slip_up"  # inertia phase until sample 8
    s["engine_speed"][5:8] = rpm_to_rad_s(700.0)  # during the shift: not judged
    assert check(s).counts["upshift_speed"] == 0
    s["engine_speed"][8] = rpm_to_rad_s(700.0)
    assert check(s).counts["upshift_speed"] == 1


def test_shift_rate_over_the_window():
    c = replace(DrivabilityConstraints.default(), max_shifts_per_window=4, shift_rate_window_s=10.0)
    s = trace(300, gear="2")
    for k in range(8):  # a shift every 2 s: 5 in the first 10 s window
        s["gear"][20 + 20 * k :] = "3" if k % 2 == 0 else "2"
    report = check(s, c)
    # shifts at 2, 4, ..., 16 s: from the 5th on, each has 4 others within 10 s before it
    assert report.counts["shift_rate"] == 4
    assert report.times["shift_rate"] == pytest.approx((10.0, 12.0, 14.0, 16.0))
    assert report.counts["dwell"] == 0


def test_lockup_in_neutral_or_during_a_shift():
    s = trace(100, lockup="locked")
    s["gear"][30:] = "4"
    s["phase"][30:32] = "slip_up"  # shifting with the clutch locked
    s["gear"][60:70] = "N"
    report = check(s)
    assert report.counts["lockup_gear"] == 2
    assert report.times["lockup_gear"] == pytest.approx((3.0, 6.0))


def test_one_step_engagement_is_not_slip_controlled():
    s = trace(100, slip_rpm=1000.0)
    s["lockup"][20] = "slip_forward"  # 1000 rpm (105 rad/s) closed in 0.1 s
    s["lockup"][21:] = "locked"
    assert check(s).counts["lockup_engagement"] == 1
    # the same slip closed over 0.6 s: 175 rad/s^2 < 250
    s["lockup"][20:26] = "slip_forward"
    assert check(s).counts["lockup_engagement"] == 0
    # a small slip may lock at once; an engagement released before it locks is no lock-in
    s = trace(100, slip_rpm=100.0)
    s["lockup"][20:] = "locked"
    s["lockup"][50:55] = "open"
    s["lockup"][55:60] = "slip_forward"
    s["lockup"][60:] = "open"
    report = check(s)
    assert report.counts["lockup_engagement"] == 0
    assert report.counts["lugging"] == 0


def test_kpis_catch_a_controller_built_without_the_constraints():
    """Issue 15's acceptance point: a schedule that locks up in 4th at ~28 km/h (~720 rpm,
    where the MPC and the DP lock today) and shifts 2 -> 3 -> 4 at 0.5 s intervals runs,
    and the closed-loop KPIs count its violations."""
    from ptctrl.evaluation.kpi import closed_loop_kpis
    from ptctrl.plant.driveline import RoadLoad
    from ptctrl.powertrain import build_powertrain, default_parameters, standstill_state
    from ptctrl.sim import simulate_closed_loop

    cycle = DriveCycle.from_arrays(
        "creep", np.array([0.0, 1.0, 9.0, 16.0]), np.array([0.0, 0.0, 30.0, 30.0])
    )
    values = default_parameters()
    road = RoadLoad.from_parameters(values)
    plant = build_powertrain("mvem")
    x0, modes = standstill_state(plant, values)

    def drive(guarded: bool):
        ctrl = BaselineController(
            cycle,
            mass=road.m,
            road_load=(road.f0, road.f2),
            shift=ShiftSchedule(upshift_kmh=(8.0, 9.0, 10.0), min_dwell_s=0.5),
            lockup=LockupSchedule(gears=(4,), engage_kmh=27.0, release_kmh=20.0),
            # without the guard: the schedules as they are, one-step lock-up
            **({} if guarded else {"guard": None}),
        )
        run = simulate_closed_loop(
            plant,
            ctrl,
            cycle.duration,
            params=values,
            dt=DT,
            inputs={"vehicle.grade": 0.0, "vehicle.wind": 0.0},
            x0=x0,
            modes=modes,
        )
        return run, closed_loop_kpis(run, cycle, controller="hand-made", plant="mvem")

    run, kpis = drive(guarded=False)
    v = kpis.drivability_violations
    assert v["lugging"] >= 1  # locked in 4th far below 1200 rpm
    assert v["dwell"] >= 2  # 1 -> 2 -> 3 -> 4 in 0.5 s steps
    assert v["lockup_engagement"] >= 1  # one-step engagement
    assert kpis.drivability_violations_total == sum(v.values()) > 0
    locked = run.result.mode("converter.lockup") == "locked"
    assert locked.any()
    assert rad_s_to_rpm(np.min(run.result["engine.w"][locked])) < 1000.0
    assert kpis.locked_speed_margin_rpm < -200.0  # the KPI shows how far below the floor
    # the same schedules behind the shift guard: every request the constraint set refuses
    # waits (the dwell, the 900 rpm floor after an upshift, no lock-up at 30 km/h in 4th,
    # ~1000 rpm locked against its 1200 rpm floor)
    run, kpis = drive(guarded=True)
    assert kpis.drivability_violations_total == 0, kpis.drivability_violations
    assert (run.result.mode("converter.lockup") == "open").all()
    assert kpis.shifts >= 2  # it still shifts, later


def test_calibration_paths_go_to_the_controllers_and_the_rest_to_the_plant() -> None:
    from ptctrl.controllers.drivability import calibration_sections, split_calibration

    assert {"drivability", "production_shift", "production_lockup"} <= set(calibration_sections())
    plant, calibration = split_calibration(
        {"vehicle.m": 1500.0, "drivability.min_dwell": 2.0, "production_shift.up_1_light": 6.0}
    )
    assert plant == {"vehicle.m": 1500.0}
    assert calibration == {"drivability.min_dwell": 2.0, "production_shift.up_1_light": 6.0}


def test_a_constraint_override_reaches_the_run_and_its_kpis() -> None:
    """--set drivability.* changes what the controllers keep and what the KPIs count: a
    dwell longer than the segment allows one shift only."""
    from ptctrl.evaluation.runner import run_closed_loop

    cycle = load_cycle("udds").segment(15.0, 30.0)  # a launch: 1->2->3 with the default
    base = run_closed_loop("production", cycle).kpis
    long_dwell = run_closed_loop("production", cycle, params={"drivability.min_dwell": 40.0})
    assert base.shifts >= 2
    assert long_dwell.kpis.shifts == 1
    assert long_dwell.kpis.drivability_violations_total == 0


def test_an_unknown_calibration_key_is_named_in_one_line(capsys) -> None:
    from ptctrl.cli.main import main

    code = main(
        ["closed-loop", "--cycle", "udds", "--duration", "5", "--controller", "production",
         "--set", "drivability.w_locked_min_9=130"]
    )  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1
    assert "drivability.w_locked_min_9" in err[0]
