"""The MVEM powertrain on shortened drive cycles and in the thesis's §3.4 scenarios."""

import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.powertrain import build_powertrain, default_parameters, run_cycle, standstill_state
from ptctrl.sim import simulate

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def plant():
    return build_powertrain()


@pytest.mark.parametrize(
    ("name", "start", "duration"), [("udds", 0.0, 300.0), ("wltc", 0.0, 250.0)]
)
def test_cycle_segment_is_tracked_with_plausible_fuel_and_closed_energy(
    plant, name, start, duration
):
    cycle = load_cycle(name).segment(start, duration)
    kpis = run_cycle(cycle, plant=plant).kpis
    assert kpis.within_2kmh_fraction >= 0.98
    # urban start of a cycle, with idling: a 1417 kg sedan, 2.3 L, 4-speed AT
    assert 6.0 < kpis.fuel_l_per_100km < 13.0
    assert abs(kpis.energy_balance_residual) < 5e-3
    assert kpis.shifts >= 4


def test_engine_braking_reverses_the_flow_and_slows_the_car_more_than_neutral():
    from ptctrl.study.engine_braking import RELEASE_AT, engine_braking_comparison

    in_gear, neutral = engine_braking_comparison(30.0)
    coast = in_gear.t > RELEASE_AT + 1.0
    assert np.all(in_gear["converter.Q"][coast] < 0.0)
    assert in_gear["vehicle.v"][-1] < neutral["vehicle.v"][-1] - 1.0
    # the turbine drives the pump: pump shaft power flows into the engine
    assert np.all(in_gear["converter.w_t"][coast] > in_gear["converter.w_p"][coast])


def test_lockup_gives_more_speed_at_the_same_throttle_and_a_jolt_at_engagement():
    from ptctrl.study.lockup import ENGAGE_AT, lockup_comparison

    open_res, locked = lockup_comparison(30.0)
    assert locked["vehicle.v"][-1] > open_res["vehicle.v"][-1] + 0.3
    after = (locked.t > ENGAGE_AT) & (locked.t < ENGAGE_AT + 2.0)
    before = (locked.t > ENGAGE_AT - 2.0) & (locked.t < ENGAGE_AT)
    assert np.max(locked["vehicle.a"][after]) > 3 * np.max(np.abs(locked["vehicle.a"][before]))
    # locked: pump and turbine turn together, except briefly while an upshift's oncoming
    # clutch pulls the turbine down harder than the lock-up clutch can hold (it slips)
    shifts = [e.t for e in locked.events if e.path == "gearbox.gear" and e.t > ENGAGE_AT]
    late = locked.t > ENGAGE_AT + 3.0
    for t_shift in shifts:
        late &= (locked.t < t_shift) | (locked.t > t_shift + 0.5)
    np.testing.assert_allclose(
        locked["converter.w_p"][late], locked["converter.w_t"][late], rtol=1e-9
    )


def test_brake_holds_the_car_on_a_ten_percent_grade_with_the_engine_idling(plant):
    params = default_parameters()
    grade = float(np.arctan(0.10))
    x0, modes = standstill_state(plant, params, grade=grade)
    inputs = {
        "engine.throttle": 0.0,
        "engine.spark_advance": 0.42,
        "engine.phi": 1.0,
        "engine.egr_area": 0.0,
        "converter.lockup_capacity": 0.0,
        "brake.command": 0.6,
        "vehicle.grade": grade,
        "vehicle.wind": 0.0,
    }
    res = simulate(plant, params, inputs, 10.0, x0=x0, modes=modes, dt=0.05)
    assert set(res.mode("brake.state")) == {"stuck"}
    assert np.max(np.abs(res["vehicle.v"])) < 1e-6
    assert abs(res["vehicle.s"][-1]) < 1e-3
    rpm = res["engine.w"] * 30 / np.pi
    assert np.all(np.abs(rpm - 750.0) < 30.0)  # idles against the converter at stall
