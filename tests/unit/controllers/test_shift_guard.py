"""The shift guard grants exactly what the drivability constraint set allows."""

from __future__ import annotations

import dataclasses

import pytest

from ptctrl.controllers.drivability import DrivabilityConstraints
from ptctrl.controllers.shift_guard import ShiftGuard, overall_ratios
from ptctrl.powertrain import default_parameters
from ptctrl.units import rpm_to_rad_s


@pytest.fixture
def guard() -> ShiftGuard:
    return ShiftGuard.from_parameters(default_parameters())


def test_overall_ratio_is_gear_times_final_drive_over_radius() -> None:
    p = default_parameters()
    expected = p["gearbox.ratio_2"] * p["final_drive.ratio"] / p["tire.r"]
    assert overall_ratios(p)[1] == pytest.approx(expected, rel=1e-12)


def test_upshift_waits_for_the_engine_speed_floor(guard: ShiftGuard) -> None:
    floor = guard.constraints.w_upshift_min
    v_at_floor = floor / guard.ratios[1]  # 2nd gear turbine speed at the floor
    assert guard.permit(10.0, 0.99 * v_at_floor, 2) == 1
    assert guard.permit(10.0, 1.01 * v_at_floor, 2) == 2


def test_kickdown_lands_on_the_lowest_gear_below_the_rev_limit(guard: ShiftGuard) -> None:
    guard.reset(4)
    w_max = guard.constraints.w_downshift_max
    v = 0.8 * w_max / guard.ratios[1]  # 2nd allowed, 1st would over-rev
    assert guard.ratios[0] * v > w_max
    assert guard.permit(10.0, v, 1) == 2


def test_no_shift_within_the_dwell_on_any_request(guard: ShiftGuard) -> None:
    v = 10.0
    guard.record(0.0, 2)
    dwell = guard.constraints.min_dwell_s
    assert guard.permit(0.5 * dwell, v, 3) == 2
    assert guard.permit(0.5 * dwell, v, 1) == 2
    assert guard.permit(dwell + 1e-6, v, 3) == 3


def test_shift_rate_is_capped_in_the_trailing_window() -> None:
    c = dataclasses.replace(
        DrivabilityConstraints.default(), max_shifts_per_window=3, min_dwell_s=0.1
    )
    g = ShiftGuard.from_parameters(default_parameters(), constraints=c)
    v = 12.0
    for k, gear in enumerate((2, 3, 2)):
        t = float(k)
        assert g.permit(t, v, gear) == gear
        g.record(t, gear)
    assert g.permit(3.0, v, 3) == 2  # a 4th shift within the 60 s window
    assert g.permit(2.0 + c.shift_rate_window_s, v, 3) == 3  # the 1st has left it


def test_lockup_only_above_the_gear_floor_and_never_while_shifting(guard: ShiftGuard) -> None:
    guard.reset(3)
    floor = guard.constraints.locked_min(3)
    v_floor = floor / guard.ratios[2]
    assert not guard.lockup_allowed(10.0, v_floor, engaged=False)
    fast = (floor + rpm_to_rad_s(300.0)) / guard.ratios[2]
    assert guard.lockup_allowed(10.0, fast, engaged=False)
    assert not guard.lockup_allowed(10.0, fast, engaged=False, shifting=True)
    guard.record(10.0, 4)
    assert not guard.lockup_allowed(10.0 + 0.5 * guard.lockup_settle_s, 1e3, engaged=False)
