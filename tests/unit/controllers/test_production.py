"""The production-like baseline (issue 15): its shift map (hysteresis, kickdown), its
calibration data, and a short UDDS run within the drivability constraints."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ptctrl.controllers.drivability import DrivabilityConstraints, check_drivability
from ptctrl.controllers.production import (
    ProductionCalibration,
    ProductionController,
    overall_ratios,
)
from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.errors import ParameterError
from ptctrl.powertrain import default_parameters
from ptctrl.units import kmh_to_m_s, rpm_to_rad_s

DT = 0.1


@pytest.fixture(scope="module")
def params():
    return default_parameters()


def test_shift_lines_follow_the_pedal_with_hysteresis():
    c = ProductionCalibration.from_parameters()
    kmh = 3.6
    assert c.upshift_speed(1, 0.0) * kmh == pytest.approx(20.0)
    assert c.upshift_speed(1, 1.0) * kmh == pytest.approx(55.0)
    assert c.upshift_speed(1, 0.55) * kmh == pytest.approx(37.5)  # halfway 0.2 .. 0.9
    for pedal in np.linspace(0.0, 1.0, 11):
        for g in (1, 2, 3):
            gap = c.upshift_speed(g, pedal) - c.downshift_speed(g + 1, pedal)
            assert gap * kmh >= 10.0 - 1e-9
        assert c.upshift_speed(1, pedal) < c.upshift_speed(2, pedal) < c.upshift_speed(3, pedal)


def test_calibration_rejects_a_map_without_hysteresis():
    with pytest.raises(ParameterError, match="hysteresis"):
        ProductionCalibration.from_parameters(
            {"production_shift.down_2_light": kmh_to_m_s(33.0)}  # above up_2_light 32 km/h
        )
    with pytest.raises(ParameterError, match="unknown key"):
        ProductionCalibration.from_parameters({"production_lockup.gears": 3.0})


class Replay:
    """Drives a :class:`ProductionController` sample by sample with a prescribed vehicle
    speed (no plant): the engine runs at the turbine speed, so any lock-up locks at once."""

    def __init__(self, ctrl: ProductionController, ratios):
        self.ctrl, self.ratios = ctrl, ratios
        ctrl.reset(0.0)
        self.gears: list[int] = []
        self.shift_times: list[float] = []

    def run(self, times, speeds):
        for t, v in zip(times, speeds, strict=True):
            w = self.ratios[self.ctrl.gear - 1] * v + 80.0  # open converter above turbine
            y = {
                "vehicle.v": v,
                "engine.spark_mbt": 0.4,
                "engine.w": w,
                "converter.w_t": w - 1.0,
                "engine.torque_brake": 60.0,
            }
            before = self.ctrl.gear
            self.ctrl.step(float(t), y)
            if self.ctrl.gear != before:
                self.shift_times.append(float(t))
            self.gears.append(self.ctrl.gear)
        return np.array(self.gears)


def test_kickdown_on_a_pedal_step(params):
    """Cruising in 4th at 50 km/h, the trace asks for 50 -> 110 km/h in 5 s: the driver's
    pedal goes to the floor and the map shifts down within 0.3 s of the step; the same
    cruise without the step stays in 4th."""
    t_step = 40.0
    cycle = DriveCycle.from_arrays(
        "kick", np.array([0.0, 25.0, t_step, t_step + 5.0]), np.array([0.0, 50.0, 50.0, 110.0])
    )
    ratios = overall_ratios(params)
    t = np.arange(0.0, t_step + 2.0, DT)
    # the car follows the trace until the step, then cannot (it stays at 50 km/h)
    v = np.minimum(np.asarray(cycle.speed_at(t)), kmh_to_m_s(50.0))
    gears = Replay(ProductionController.from_parameters(cycle, params), ratios).run(t, v)
    assert gears[t < t_step][-1] == 4
    assert gears[(t >= t_step) & (t < t_step + 0.3)].min() <= 3
    cruise = DriveCycle.from_arrays(
        "cruise", np.array([0.0, 25.0, 60.0]), np.array([0, 50.0, 50.0])
    )
    ctrl = ProductionController.from_parameters(cruise, params)
    replay = Replay(ctrl, ratios)
    assert replay.run(t, np.asarray(cruise.speed_at(t)))[t >= t_step].min() == 4
    # the kickdown itself: a floored pedal (unfiltered) drops as many gears as the lines
    # allow, 4 -> 2 at 50 km/h (the 2 -> 1 line at full pedal is 30 km/h); half a pedal
    # does not shift
    v50 = kmh_to_m_s(50.0)
    assert ctrl.target_gear(t_step + 5.0, v50, pedal=0.05, throttle=1.0) == 2
    assert ctrl.target_gear(t_step + 5.0, v50, pedal=0.05, throttle=0.5) == 4
    # ... but never into an engine speed above the constraint's (less the margin): with
    # 2500 rpm allowed, 2nd (2575 rpm) is out, 3rd (1770 rpm) in (the guard's call)
    k = replace(ctrl.constraints, w_downshift_max=rpm_to_rad_s(2500.0))
    low = ProductionController.from_parameters(cruise, params, constraints=k, initial_gear=4)
    assert low.gear == 4
    assert low.target_gear(t_step + 5.0, v50, pedal=0.05, throttle=1.0) == 3
    assert low.guard.permit(t_step + 5.0, v50, 2) == 3


def test_hysteresis_no_hunting_around_a_shift_point(params):
    """Speed dithering ±3 km/h around the 3 -> 4 upshift speed at a steady pedal: one
    upshift, no downshift (the downshift line is 10 km/h lower)."""
    c = ProductionCalibration.from_parameters()
    v_up = c.upshift_speed(3, 0.0)
    t = np.arange(0.0, 80.0, DT)
    ramp = np.clip(t / 30.0, 0.0, 1.0) * v_up
    v = ramp + (t > 30.0) * kmh_to_m_s(3.0) * np.sin(2 * np.pi * t / 4.0)
    cycle = DriveCycle.from_arrays("dither", t, v * 3.6)
    replay = Replay(ProductionController.from_parameters(cycle, params), overall_ratios(params))
    gears = replay.run(t, v)
    late = gears[t > 35.0]
    assert late[-1] == 4
    assert np.all(np.diff(late) >= 0)  # no downshift after the upshift
    dwell = DrivabilityConstraints.default().min_dwell_s
    assert np.all(np.diff(replay.shift_times) >= max(dwell, c.min_dwell_s) - 1e-9)


def test_shift_guards_keep_the_constraints(params):
    """With the dwell and the least speed after an upshift raised, the controller waits."""
    k = replace(DrivabilityConstraints.default(), min_dwell_s=5.0)
    cycle = DriveCycle.from_arrays("ramp", np.array([0.0, 30.0]), np.array([0.0, 90.0]))
    ratios = overall_ratios(params)
    ctrl = ProductionController.from_parameters(cycle, params, constraints=k)
    replay = Replay(ctrl, ratios)
    t = np.arange(0.0, 30.0, DT)
    replay.run(t, np.asarray(cycle.speed_at(t)))
    assert len(replay.shift_times) >= 2
    assert np.all(np.diff(replay.shift_times) >= 5.0 - 1e-9)


def test_short_udds_segment_keeps_every_constraint():
    """UDDS 0-80 s on the mean-value plant: launches, upshifts, a lock-up in 3rd from
    ~40 km/h (slip-controlled), downshifts to the stop; 0 violations of every kind."""
    from ptctrl.evaluation.runner import run_closed_loop

    cycle = load_cycle("udds").segment(0.0, 80.0)
    run = run_closed_loop("production", cycle)
    assert run.kpis.drivability_violations_total == 0, run.kpis.drivability_violations
    report = check_drivability(run.run)
    assert report.ok
    res = run.run.result
    lockup = res.mode("converter.lockup")
    assert (lockup == "locked").any()  # it did lock up
    gears = res.mode("gearbox.gear")
    assert set(gears[lockup != "open"]) <= {"3", "4"}
    assert run.kpis.speed_rms_error_kmh < 1.0
    # the engagement slipped for more than one sample
    assert (lockup == "slip_forward").sum() >= 2
