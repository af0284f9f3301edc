"""The planners and the MPC layer under the drivability constraint set (issue 15).

The DP and the shift MPC's gear plan keep the per-gear locked-converter floor and the
engine-speed limits after a shift of :class:`DrivabilityConstraints`; an over-demanding
trace is saturated instead of aborting; every shift of the MPC's controllers passes the
:class:`ShiftGuard`; the MPC never applies throttle and brake together.
"""

from __future__ import annotations

import numpy as np
import pytest

from ptctrl.controllers import ShiftSchedule
from ptctrl.controllers.drivability import DrivabilityConstraints, check_drivability
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.errors import PtctrlError
from ptctrl.evaluation.runner import grade_rad
from ptctrl.mpc import shift_mpc
from ptctrl.mpc.dp import (
    N_STATES,
    DpController,
    DpResult,
    DpSettings,
    optimal_gears,
    road_load,
    transition_costs,
)
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.quasi_static import QuasiStaticPowertrain
from ptctrl.mpc.receding_horizon import RecedingHorizon, exclusive_pedals
from ptctrl.mpc.shift_mpc import ShiftMpc, ShiftMpcSettings, plan_gears
from ptctrl.mpc.solvers import SolveResult
from ptctrl.powertrain import default_parameters, run_cycle
from ptctrl.units import kmh_to_m_s


@pytest.fixture(scope="module")
def model() -> QuasiStaticPowertrain:
    return QuasiStaticPowertrain()


def _shifts(gear: np.ndarray) -> np.ndarray:
    """Indices ``k`` where ``gear[k] != gear[k - 1]``."""
    return np.flatnonzero(np.diff(gear) != 0) + 1


def test_the_model_takes_its_locked_floors_from_the_constraint_set(model):
    c = DrivabilityConstraints.default()
    assert np.allclose(model.lockup_min_speed, c.w_locked_min)
    assert np.all(model.lockup_min_speed > 1.5 * model.w_idle)  # not idle any more
    # a locked point just below the 4th-gear floor is infeasible, just above it feasible
    v = (c.locked_min(4) + np.array([-2.0, 2.0])) / model.turbine_speed(1.0, 4)
    op = model.operating_points(v, 0.0, 4, True)
    assert op.feasible.tolist() == [False, True]
    assert np.isinf(op.shortfall[0])  # a rule, never saturated


def test_dp_keeps_the_per_gear_floors_and_the_shift_speed_limits(model):
    c = model.constraints
    res = optimal_gears(load_cycle("udds").segment(0.0, 300.0), model=model)
    g, lk, w = res.gear, res.lockup, res.engine_speed
    assert lk.any()
    assert np.all(w[lk] >= model.lockup_min_speed[g[lk] - 1])
    v = np.asarray(load_cycle("udds").segment(0.0, 300.0).speed_at(res.time))
    for k in _shifts(np.r_[1, g]) - 1:
        if k == 0:
            continue
        w_lands = model.turbine_speed(v[k], g[k])
        if g[k] > g[k - 1]:
            assert w_lands >= c.w_upshift_min
        else:
            assert w_lands <= c.w_downshift_max
    assert not res.infeasible.any()
    assert res.summary()["infeasible_time_s"] == 0.0


def test_a_higher_floor_from_the_parameters_reaches_the_planner():
    cycle = load_cycle("udds").segment(0.0, 300.0)
    low = QuasiStaticPowertrain()
    high = QuasiStaticPowertrain(
        engine=low.engine,
        converter=low.converter,
        params={"drivability.w_locked_min_4": 2000 * np.pi / 30},
    )
    assert high.lockup_min_speed[3] == pytest.approx(2000 * np.pi / 30)
    a, b = optimal_gears(cycle, model=low), optimal_gears(cycle, model=high)
    locked4 = [np.sum(r.lockup & (r.gear == 4)) for r in (a, b)]
    assert locked4[1] < locked4[0]
    assert np.all(b.engine_speed[b.lockup & (b.gear == 4)] >= 2000 * np.pi / 30)


def test_transitions_forbid_shifts_outside_the_engine_speed_limits():
    c = DrivabilityConstraints.default()
    # turbine speeds of gears 1-4 at one step: 3rd lands below the upshift floor,
    # 1st above the downshift ceiling
    w = np.array([[c.w_downshift_max + 10.0, 300.0, c.w_upshift_min - 5.0, 60.0]])
    t = transition_costs(DpSettings(), w, c)[0]
    g2, g3, g1 = 2 * 1, 2 * 2, 0  # open states of gears 2, 3, 1
    assert np.isinf(t[g2, g3])  # 2 -> 3 would land below w_upshift_min
    assert np.isinf(t[g2, g1])  # 2 -> 1 would land above w_downshift_max
    assert np.isfinite(t[g3, g2])  # 3 -> 2 lands at 300 rad/s: allowed
    assert np.all(np.isfinite(t[np.arange(0, N_STATES, 2), np.arange(0, N_STATES, 2)]))


def test_dp_with_steps_shorter_than_the_dwell_keeps_it(model):
    cycle = load_cycle("udds").segment(0.0, 200.0)
    res = optimal_gears(cycle, model=model, settings=DpSettings(dt=0.5))
    times = res.time[_shifts(res.gear)]
    assert times.size > 5
    assert np.min(np.diff(times)) >= model.constraints.min_dwell_s - 1e-9


def _impossible_launch() -> DriveCycle:
    """0 -> 100 km/h in 4 s: about 7 m/s², twice what the car can do."""
    return DriveCycle.from_arrays("impossible", [0.0, 1.0, 5.0, 15.0], [0.0, 0.0, 100.0, 100.0])


def test_dp_saturates_a_trace_beyond_the_car(model):
    res = optimal_gears(_impossible_launch(), model=model)  # no exception
    bad = res.infeasible
    assert 3 <= bad.sum() <= 5  # the launch's four seconds
    assert res.summary()["infeasible_time_s"] == pytest.approx(bad.sum() * res.settings.dt)
    assert not res.lockup[bad].any()  # converter open: its torque multiplication
    assert res.gear[bad][0] == 1
    assert np.all(res.gear[bad] <= 3)
    assert np.all(res.throttle[bad] > 0.99)  # full load: the most it can give
    assert np.all(np.isfinite(res.fuel_g))
    assert res.cost > 1e4
    assert not bad[-5:].any()  # at 100 km/h cruise it is feasible again


def test_plan_saturates_a_steep_launch_and_an_impossible_preview(model):
    # +8 % from rest to 50 km/h in 5 s (2.8 m/s² on top of 0.8 m/s² of grade)
    speeds = np.linspace(0.0, kmh_to_m_s(50.0), 6)
    plan = plan_gears(model, speeds, 1, False, DpSettings(), grade=grade_rad(8.0))
    assert plan.infeasible.any()
    assert np.all(plan.gear == 1)
    assert not plan.lockup[plan.infeasible].any()
    # the same launch on the level is feasible
    level = plan_gears(model, speeds, 1, False, DpSettings())
    assert not level.infeasible.any()
    # a preview beyond the car: a plan, low gear, converter open
    v = np.asarray(_impossible_launch().speed_at(np.arange(0.0, 16.0)), float)
    plan = plan_gears(model, v, 1, False, DpSettings())
    assert plan.infeasible[1:5].all()
    assert plan.gear[1] == 1
    assert not plan.lockup[:5].any()


def test_plan_obeys_the_upshift_floor(model):
    # 0 -> 15 km/h: 2nd gear would land below 900 rpm all the way
    speeds = np.linspace(0.5, kmh_to_m_s(15.0), 11)
    plan = plan_gears(model, speeds, 1, False, DpSettings(), max_shifts=3)
    assert np.all(plan.gear == 1)
    w_2 = model.turbine_speed(speeds[:-1], 2)
    assert np.all(w_2 < model.constraints.w_upshift_min)


def test_shift_mpc_gear_fallback_cannot_reverse_within_the_dwell(model, monkeypatch):
    """The plan fails for 0.3 s; the fallback schedule wants 1st (its thresholds are
    high), the plan 2nd or 3rd: without the guard the car would shift down and back up
    within 0.1-0.3 s."""
    original = shift_mpc.plan_gears

    def failing(*args, **kwargs):
        t = failing.t
        if 6.0 <= t < 6.3:
            raise PtctrlError("no plan")
        return original(*args, **kwargs)

    failing.t = 0.0
    monkeypatch.setattr(shift_mpc, "plan_gears", failing)
    cycle = DriveCycle.from_arrays("ramp", [0.0, 0.5, 6.0, 10.0], [0.0, 0.0, 30.0, 30.0])
    ctrl = ShiftMpc(cycle, ShiftMpcSettings(throttle="driver"), model=model)
    ctrl.schedule = ShiftSchedule(upshift_kmh=(60.0, 80.0, 100.0))
    step = ctrl.step

    def timed(t, y):
        failing.t = t
        return step(t, y)

    ctrl.step = timed  # type: ignore[method-assign]
    run = run_cycle(cycle, controller=ctrl, dt=0.1)
    infos = [a.info for a in run.run.actions]
    assert ctrl.fallbacks["gear"] == 3
    assert any("guard_blocked" in i for i in infos)  # the guard had something to block
    t_shift = np.array([t for t, _ in ctrl.guard.shifts])
    assert np.all(np.diff(t_shift) >= ctrl.guard.constraints.min_dwell_s - 1e-9)
    report = check_drivability(run.run)
    assert report.counts["dwell"] == 0
    assert report.counts["reversal"] == 0


def _y(v: float) -> dict[str, float]:
    """Measurements of a car at ``v`` [m/s] in 2nd with the converter near lock."""
    w_t = 19.41 * v
    return {
        "vehicle.v": v,
        "engine.w": w_t + 5.0,
        "engine.torque_brake": 40.0,
        "converter.w_t": w_t,
        "engine.spark_mbt": 0.5,
    }


def test_dp_replay_shifts_only_through_the_guard():
    # a plan that asks for a shift every 0.5 s (a DP on shorter steps, a lead, a delay)
    times = np.arange(0.0, 6.0, 0.5)
    gear = np.array([2, 3] * 6)
    n = times.size
    plan = DpResult(
        "synthetic",
        times,
        gear,
        np.zeros(n, bool),
        np.zeros(n),
        0.0,
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
    )
    params = default_parameters()
    cycle = DriveCycle.from_arrays("cruise", [0.0, 10.0], [40.0, 40.0])
    mass, road = road_load(params)
    guard = ShiftGuard.from_parameters(params)
    ctrl = DpController(plan, cycle, mass, road, guard=guard, initial_gear=2)
    gears = []
    for t in np.arange(0.0, 6.0, 0.1):
        action = ctrl.step(float(t), _y(kmh_to_m_s(40.0)))
        gears.append(action.info["gear"])
    t_shift = np.array([t for t, _ in guard.shifts])
    assert t_shift.size >= 3
    assert np.all(np.diff(t_shift) >= guard.constraints.min_dwell_s - 1e-9)
    assert gears[0] == 2  # started in the initial gear: no shift at t = 0
    ctrl.reset(0.0)
    assert ctrl.gear == 2
    assert guard.shifts == []


def test_pedals_are_exclusive():
    assert exclusive_pedals(0.3, 0.1) == (0.3, 0.0)
    assert exclusive_pedals(0.05, 0.4) == (0.0, 0.4)
    assert exclusive_pedals(0.2, 0.0) == (0.2, 0.0)
    assert exclusive_pedals(0.0, 0.0) == (0.0, 0.0)


def test_receding_horizon_never_applies_both_pedals():
    rh = RecedingHorizon(default_parameters(), MpcProblem())
    tr = rh.variant("open").tr
    X = np.zeros((tr.N + 1, tr.nX))
    U = np.zeros((tr.N, tr.nU))
    U[:, 0], U[:, 1] = 0.3, 0.1  # a plan with both pedals
    res = SolveResult(tr.pack(X, U), 0.0, True, "ok", 1, 0.0, None)
    P = np.zeros((tr.N + 1, 5))
    info: dict = {}
    assert rh.apply(0.0, "open", res, P, (0.0, 0.0), info) == (0.3, 0.0)
    assert info["fallback"] is None
    # the shifted-plan fallback too
    bad = SolveResult(res.w, 0.0, False, "failed", 1, 0.0, None)
    U[:, 0], U[:, 1] = 0.02, 0.5
    rh.plan = type(rh.plan)("open", tr.pack(X, U), None, 0.0)  # type: ignore[misc]
    assert rh.apply(0.1, "open", bad, P, (0.0, 0.0), info) == (0.0, 0.5)
    assert info["fallback"] == "plan"
