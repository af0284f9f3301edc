"""Issue 7 acceptance on the 20 s WOT launch: multi-cycle vs mean-value powertrain.

Slow (minutes: the crank-angle engine has twelve stroke events per engine cycle); the
launches run once per session and every test reads them.
"""

import math

import numpy as np
import pytest

from ptctrl.analysis.torque_ripple import ripple_by_gear
from ptctrl.controllers import PedalProfile
from ptctrl.controllers.shift_schedule import ShiftSchedule
from ptctrl.powertrain import default_parameters
from ptctrl.powertrain.scenarios import run_profile
from ptctrl.study.launch_multicycle import IDLE_RPM, RECORD_DT, agreement, sampled_speed

pytestmark = [pytest.mark.integration, pytest.mark.slow]

RPM = math.pi / 30
T_FINAL = 20.0


@pytest.fixture(scope="module")
def launches():
    params = {"engine.w_idle": IDLE_RPM * RPM}
    out = {}
    for engine in ("mvem", "multicycle"):
        out[engine] = run_profile(
            PedalProfile(throttle=lambda _t: 1.0),
            T_FINAL,
            params=params,
            engine=engine,
            dt=0.1,
            record_dt=RECORD_DT if engine == "multicycle" else None,
        ).result
    return out


def test_vehicle_speed_within_5_percent_after_2_s(launches):
    a = agreement(launches["mvem"], launches["multicycle"], after_s=2.0)
    assert a["speed_max_deviation"] < 0.05


def test_fuel_within_10_percent(launches):
    a = agreement(launches["mvem"], launches["multicycle"], after_s=2.0)
    assert abs(a["fuel_deviation"]) < 0.10


def test_turbine_firing_ripple_at_least_10_db_below_the_pump(launches):
    mc = launches["multicycle"]
    gear = np.array([float(g) for g in mc.mode("gearbox.gear")])
    table = ripple_by_gear(
        mc.t,
        mc["engine.theta"],
        mc["converter.pump.tau"],
        mc["converter.turbine.tau"],
        gear,
        mc["engine.w"],
    )
    assert {r.gear for r in table.rows} >= {1, 2}
    for row in table.rows:
        assert row.attenuation_db >= 10.0, row


def test_shifts_follow_the_schedule_and_the_speed_stays_below_the_limiter(launches):
    mc = launches["multicycle"]
    # replay the schedule on the recorded speed at the controller samples (10 Hz): the
    # gears it commands are the run's, at the same instants
    schedule = ShiftSchedule()
    schedule.reset(1)
    expected = []
    for t in np.arange(0.0, T_FINAL + 1e-9, 0.1):
        v = float(np.interp(t, mc.t, mc["vehicle.v"]))
        gear = schedule.update(float(t), v)
        if gear is not None:
            expected.append((round(float(t), 6), str(gear)))
    shifts = [(round(e.t, 6), e.after) for e in mc.events if e.path == "gearbox.gear"]
    assert shifts == expected
    assert [g for _, g in shifts] == ["2", "3", "4"]
    # every shift completes: the oncoming clutch locks within 0.5 s
    locks = [e.t for e in mc.events if e.path == "gearbox.phase" and e.after == "engaged"]
    for t_shift, _ in shifts:
        assert any(t_shift <= t_lock < t_shift + 0.5 for t_lock in locks)
    limiter = default_parameters("mvem")["engine.w_limit"]
    assert np.max(mc["engine.w"]) < limiter


def test_sampled_speed_is_the_crank_speed_at_each_cycle_start(launches):
    mc = launches["multicycle"]
    sampled = sampled_speed(mc)
    changes = np.flatnonzero(np.diff(sampled) != 0) + 1
    assert len(changes) > 4 * 20  # four cylinder cycle starts per engine cycle
    # latched within one output sample (1 ms) of the event: the crank speed then
    err = np.abs(sampled[changes] - mc["engine.w"][changes]) / mc["engine.w"][changes]
    assert np.median(err) < 0.01


def test_energy_balance_residual_below_1_percent(launches):
    for res in launches.values():
        assert abs(res.energy_balance().residual) < 0.01
