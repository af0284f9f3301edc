"""Mid-cycle starts (issue 15): a run from ``start`` where the trace moves begins in the
trimmed steady state at the trace's speed and acceleration there, so the speed error
stays small from the first sample instead of a catch-up from standstill."""

from __future__ import annotations

import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.errors import SimulationError
from ptctrl.evaluation.runner import run_closed_loop, start_gear
from ptctrl.powertrain import build_powertrain, default_parameters
from ptctrl.powertrain.moving_start import effective_mass, equivalent_grade, moving_state
from ptctrl.units import m_s_to_kmh

#: Acceptance: speed error over the first 2 s of a start where the trace moves [km/h].
MAX_ERROR_KMH = 1.0


def first_seconds_error(run, seconds: float = 2.0) -> float:
    res = run.run.result
    t = res.t
    error = m_s_to_kmh(np.asarray(run.cycle.speed_at(t)) - res["vehicle.v"])
    return float(np.max(np.abs(error[t <= seconds + 1e-9])))


@pytest.mark.parametrize(
    ("cycle", "start"),
    [
        ("udds", 60.0),  # 39 km/h, +0.18 m/s², 3rd
        ("udds", 170.0),  # 36 km/h, +0.94 m/s², 3rd
        ("udds", 320.0),  # 44 km/h, -1.21 m/s² (braking), 3rd
        ("udds", 700.0),  # 22 km/h, +0.49 m/s², 2nd
        ("wltc", 650.0),  # 57 km/h, -0.22 m/s², 4th
        ("wltc", 1600.0),  # 110 km/h, -0.28 m/s², 4th
    ],
)
def test_production_starts_on_the_trace(cycle, start):
    """Measured max errors over 2 s: 0.22, 0.51, 0.71, 0.52, 0.24, 0.10 km/h (from a
    standstill the first 2 s would miss the trace by its whole speed)."""
    full = load_cycle(cycle)
    run = run_closed_loop("production", full, start=start, duration=4.0)
    res = run.run.result
    assert res["vehicle.v"][0] == pytest.approx(float(full.speed_at(start)), abs=1e-6)
    assert first_seconds_error(run) <= MAX_ERROR_KMH
    # the controller starts in the gear the plant starts in (the map's at a light pedal)
    gear = start_gear("production", float(full.speed_at(start)), default_parameters())
    assert res.mode("gearbox.gear")[0] == str(gear) == str(run.controller.initial_gear)
    assert run.kpis.drivability_violations_total == 0


def test_thesis_starts_on_the_trace_in_its_schedule_gear():
    """UDDS at 520 s (26 km/h, +0.76 m/s²): Table 3.3 puts 26 km/h in 2nd; error 0.35."""
    run = run_closed_loop("thesis", load_cycle("udds"), start=520.0, duration=4.0)
    assert run.run.result.mode("gearbox.gear")[0] == "2"
    assert first_seconds_error(run) <= MAX_ERROR_KMH


def test_trimmed_state_accelerates_with_the_trace():
    """The trimmed state on the equivalent grade, released on the real grade with the
    trimmed inputs held: the car's acceleration at the first instant is the trace's (the
    equivalent grade carries the inertia of what turns rigidly with the wheels), and the
    engine, in torque balance with the open converter's pump, does not jump."""
    from ptctrl.sim.simulator import Simulator

    plant, values = build_powertrain("mvem"), default_parameters()
    for speed, accel, gear, grade in ((15.0, 0.8, 3, 0.0), (20.0, 0.3, 4, 0.04)):
        theta = equivalent_grade(values, speed=speed, acceleration=accel, gear=gear, grade=grade)
        m_eff = effective_mass(values, gear)
        assert values["vehicle.m"] < m_eff < 1.1 * values["vehicle.m"]
        assert np.sin(theta) > np.sin(grade) + 0.95 * accel / 9.81
        x0, modes, inputs = moving_state(
            plant, values, speed=speed, acceleration=accel, gear=gear, grade=grade
        )
        assert modes["gearbox.gear"] == str(gear)
        assert modes["converter.lockup"] == "open"
        assert x0["engine.w"] > x0["converter.w_t"]  # the engine drives the converter
        sim = Simulator(plant, values)
        u = np.array([inputs[n] for n in plant.input_names])
        sim.reset(0.0, x0, modes, u=u)
        w0 = sim.state_dict()["engine.w"]
        sim.advance(0.05)
        v1 = sim.state_dict()["vehicle.v"]
        assert (v1 - speed) / 0.05 == pytest.approx(accel, abs=0.08)
        assert abs(sim.state_dict()["engine.w"] - w0) < 2.0  # rad/s in 50 ms


def test_start_at_rest_is_a_standstill_start():
    """UDDS at 400 s is at rest: the car idles in 1st with the brake held."""
    run = run_closed_loop("production", load_cycle("udds"), start=400.0, duration=2.0)
    res = run.run.result
    assert res["vehicle.v"][0] == pytest.approx(0.0, abs=1e-9)
    assert res.mode("gearbox.gear")[0] == "1"


def test_multicycle_start_in_motion_is_one_clear_error():
    with pytest.raises(SimulationError, match="mean-value plant only") as exc:
        run_closed_loop("production", load_cycle("udds"), plant="multicycle", start=200.0)
    assert "\n" not in str(exc.value)


def test_start_beyond_the_start_gear_saturates_to_a_lower_gear():
    """WLTC at 1560 s on +8 % (102 km/h, +0.44 m/s²) asks more than 4th gives at full
    throttle (no trim): the start drops to the gear that holds it (3rd) and runs on the
    trace (measured max error 0.55 km/h over 2 s)."""
    from ptctrl.evaluation.runner import grade_rad

    full = load_cycle("wltc")
    speed = float(full.speed_at(1560.0))
    assert start_gear("production", speed, default_parameters()) == 4
    run = run_closed_loop("production", full, start=1560.0, duration=3.0, grade=grade_rad(8.0))
    assert run.controller.initial_gear == 3
    assert first_seconds_error(run) <= MAX_ERROR_KMH
    assert run.kpis.drivability_violations_total == 0


def test_braking_start_trims_without_casadi_warnings(capfd):
    """UDDS at 325 s (30 km/h, −0.67 m/s²): the trim's Newton steps leave the model's
    domain on the way (NaN, then the least-squares fallback); that stays inside the solver,
    nothing of CasADi's reaches the terminal (before the fix: seven NaN warnings)."""
    run = run_closed_loop("production", load_cycle("udds"), start=325.0, duration=2.0)
    assert first_seconds_error(run) <= MAX_ERROR_KMH
    out, err = capfd.readouterr()
    assert "CasADi" not in out + err
