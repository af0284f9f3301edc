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


class _Replay:
    """Drives :class:`GuardedSchedules` with a prescribed speed (no plant)."""

    def __init__(self, schedules):
        self.s = schedules
        schedules.reset(1)

    def run(self, times, speeds):
        gears, caps = [], []
        for t, v in zip(times, speeds, strict=True):
            w_t = self.s.guard.turbine_speed(v, self.s.gear)
            y = {"engine.w": w_t + 30.0, "converter.w_t": w_t, "engine.torque_brake": 40.0}
            _, cap = self.s.step(float(t), float(v), y)
            gears.append(self.s.gear)
            caps.append(cap)
        return np.array(gears), np.array(caps)


def _thesis_schedules():
    from ptctrl.controllers.shift_guard import ShiftGuard
    from ptctrl.controllers.shift_schedule import GuardedSchedules, LockupSchedule, ShiftSchedule
    from ptctrl.powertrain import default_parameters

    guard = ShiftGuard.from_parameters(default_parameters())
    return GuardedSchedules(ShiftSchedule(), LockupSchedule(), guard)


def test_guard_delays_the_thesis_upshift_into_a_too_low_engine_speed():
    """Table 3.3's 1 -> 2 at 15 km/h would land the turbine at 15/3.6 * 19.4 = 81 rad/s
    (770 rpm), below the 900 rpm floor: the guard lets it happen at 900 rpm, 17.5 km/h."""
    from ptctrl.units import kmh_to_m_s, rad_s_to_rpm

    s = _thesis_schedules()
    t = np.arange(0.0, 20.0, 0.1)
    v = kmh_to_m_s(t)  # 1 km/h per second
    gears, _ = _Replay(s).run(t, v)
    first = int(np.flatnonzero(gears == 2)[0])
    w_after = s.guard.turbine_speed(v[first], 2)
    assert rad_s_to_rpm(w_after) >= 900.0
    assert rad_s_to_rpm(s.guard.turbine_speed(v[first - 1], 2)) < 900.0
    assert 17.0 < t[first] < 18.0


def test_guard_caps_the_shift_rate_of_a_hunting_schedule():
    """A speed dithering ±7 km/h around the 2 <-> 3 threshold every 3.2 s makes Table 3.3
    (5 km/h hysteresis, its own 1.5 s dwell) ask for a shift every 1.6 s; the guard grants
    at most the constraint set's 12 in any 60 s."""
    from ptctrl.controllers.drivability import DrivabilityConstraints
    from ptctrl.units import kmh_to_m_s

    s = _thesis_schedules()
    t = np.arange(0.0, 120.0, 0.1)
    v = kmh_to_m_s(np.where(t < 5.0, 6.0 * t, 28.0 + 7.0 * np.sign(np.sin(2 * np.pi * t / 3.2))))
    _Replay(s).run(t, v)
    times = np.array([ts for ts, _ in s.guard.shifts])
    k = DrivabilityConstraints.default()
    assert len(times) > 12  # it shifts, ...
    for ts in times:  # ... but never beyond the rate
        assert np.sum((times > ts - k.shift_rate_window_s + 1e-9) & (times <= ts)) <= 12
    assert np.all(np.diff(times) >= 1.5 - 1e-9)
