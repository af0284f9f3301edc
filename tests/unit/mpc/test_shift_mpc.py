"""Shift MPC: exact integer decision, closed loop on the plant, counted fallbacks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.errors import PtctrlError
from ptctrl.mpc import shift_mpc
from ptctrl.mpc.dp import N_STATES, DpSettings, transition_costs
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.quasi_static import QuasiStaticPowertrain
from ptctrl.mpc.shift_mpc import ShiftMpc, ShiftMpcSettings, plan_gears
from ptctrl.powertrain import default_parameters, run_cycle
from ptctrl.units import kmh_to_m_s


@pytest.fixture(scope="module")
def model() -> QuasiStaticPowertrain:
    return QuasiStaticPowertrain()


@pytest.mark.parametrize("max_shifts", [1, 2])
def test_plan_is_the_best_sequence_with_at_most_max_shifts(model, max_shifts):
    costs = DpSettings()
    speeds = np.array([8.0, 9.5, 11.0, 12.0, 12.5])  # [m/s], 1 s apart
    plan = plan_gears(model, speeds, gear=2, locked=False, costs=costs, max_shifts=max_shifts)
    op = model.stage_table(speeds, costs.dt)
    H = speeds.size - 1
    stage = (op.fuel_rate * costs.dt * 1e3).reshape(H, N_STATES)
    w_t = model.turbine_speed(speeds[:-1, None], np.arange(1, 5)[None, :])
    trans = transition_costs(costs, w_t)
    best = np.inf
    for seq in itertools.product(range(N_STATES), repeat=H):
        gears = [2, *(s // 2 + 1 for s in seq)]
        if sum(a != b for a, b in itertools.pairwise(gears)) > max_shifts:
            continue
        prev, cost = 2 * (2 - 1), 0.0
        for k, s in enumerate(seq):
            cost += trans[k, prev, s] + stage[k, s]
            prev = s
        best = min(best, cost)
    assert plan.cost == pytest.approx(best, rel=1e-12)
    assert np.count_nonzero(np.diff(np.r_[2, plan.gear])) <= max_shifts


def test_more_admissible_shifts_never_cost_more(model):
    # a launch to 60 km/h over 30 s: the optimum wants several upshifts
    speeds = np.linspace(2.0, kmh_to_m_s(60), 31)
    costs = [
        plan_gears(model, speeds, 1, False, DpSettings(), max_shifts=m).cost for m in (0, 1, 2, 3)
    ]
    assert np.all(np.diff(costs) <= 1e-9)
    assert costs[2] < costs[1] < costs[0]  # the second shift is worth something here


def test_plan_keeps_the_gear_during_the_dwell(model):
    speeds = np.linspace(4.0, 16.0, 9)
    plan = plan_gears(model, speeds, 1, False, DpSettings(), shift_now=False)
    assert plan.gear[0] == 1


@pytest.mark.slow
def test_shift_mpc_drives_60_s_of_udds_with_no_more_shifts_than_the_baseline(model):
    cycle = load_cycle("udds").segment(0.0, 60.0)
    params = default_parameters()
    baseline = run_cycle(cycle, params=params, dt=0.1)
    ctrl = ShiftMpc(cycle, params=params, model=model)
    assert ctrl.lockup.converter is model.converter  # model-based slip control
    run = run_cycle(cycle, params=params, controller=ctrl, dt=0.1)
    assert run.kpis.shifts <= baseline.kpis.shifts
    assert run.kpis.speed_rms_error_kmh < 1.0
    # smoother (slip-controlled lock-up, fewer shifts) and cheaper (earlier lock-up)
    assert run.kpis.jerk_rms_m_s3 < baseline.kpis.jerk_rms_m_s3
    assert run.kpis.fuel_g < baseline.kpis.fuel_g
    infos = [a.info for a in run.run.actions]
    assert all("solve_time_s" in i for i in infos)
    assert any(i.get("mode") == "mpc" for i in infos)
    assert sum(ctrl.fallbacks.values()) == 0
    # engine speed within idle … limiter (the idle controller may dip a little at launch)
    w = run.run.result["engine.w"]
    assert np.all(w <= model.w_max)
    assert np.all(w >= 0.85 * model.w_idle)


def _launch() -> DriveCycle:
    return DriveCycle.from_arrays("launch", [0.0, 0.5, 4.0], [0.0, 0.0, 15.0])


def test_forced_solver_failure_falls_back_and_is_counted(model):
    cycle = _launch()
    ctrl = ShiftMpc(cycle, problem=MpcProblem(max_iter=0), model=model)
    run = run_cycle(cycle, controller=ctrl, dt=0.1)
    infos = [a.info for a in run.run.actions if a.info.get("mode") == "mpc"]
    assert infos, "the MPC never ran"
    assert all(not i["success"] and i["fallback"] == "driver" for i in infos)
    assert ctrl.fallbacks["driver"] == len(infos)
    assert run.run.actions[-1].info["fallbacks"]["driver"] == len(infos)
    assert run.kpis.speed_max_error_kmh < 5.0


def test_a_gear_plan_failure_uses_the_schedule_and_is_counted(model, monkeypatch):
    def no_plan(*args, **kwargs):
        raise PtctrlError("no feasible gear sequence")

    monkeypatch.setattr(shift_mpc, "plan_gears", no_plan)
    cycle = _launch()
    ctrl = ShiftMpc(cycle, ShiftMpcSettings(throttle="driver"), model=model)
    run = run_cycle(cycle, controller=ctrl, dt=0.1)
    assert ctrl.fallbacks["gear"] == len(run.run.actions)
    assert run.kpis.speed_max_error_kmh < 5.0


def test_nlp_method_reuses_the_winning_solve_for_the_pedals(model):
    # up to 25 km/h: an upshift to 2nd lands above the least engine speed after an
    # upshift (900 rpm from ~17.5 km/h), so the enumeration has candidates to compare
    cycle = DriveCycle.from_arrays("ramp", [0.0, 0.5, 8.0, 12.0], [0.0, 0.0, 25.0, 25.0])
    ctrl = ShiftMpc(cycle, ShiftMpcSettings(gear_method="nlp"), model=model)
    run = run_cycle(cycle, controller=ctrl, dt=0.1)
    infos = [a.info for a in run.run.actions]
    solved = [i for i in infos if i.get("nlp_candidates", 0) > 1]
    assert solved, "the NLP enumeration never compared gear sequences"
    # where the winner assumed the applied gear and lock-up, its solve set the pedals
    # (no second solve); elsewhere the throttle MPC solved with the planned gears
    reused = [i for i in solved if i.get("mode") == "mpc" and "mpc_solve_time_s" not in i]
    assert reused
    assert all(i["success"] for i in reused)
    assert sum(ctrl.fallbacks.values()) == 0
    assert run.kpis.speed_max_error_kmh < 5.0


def test_preview_costs_equal_the_full_stage_table(model):
    """The cached preview rows give the plans and costs of the full stage table."""
    cycle = load_cycle("udds").segment(0.0, 120.0)
    preview = shift_mpc.PreviewCosts(model, 1.0)
    for n in range(150, 450, 7):  # samples 0.7 s apart: rows are reused and added
        t = 0.1 * n
        speeds = np.asarray(cycle.speed_at(t + np.arange(31.0)), float)
        speeds[0] *= 0.97  # the measured speed differs from the trace
        full = plan_gears(model, speeds, 2, False, DpSettings())
        cached = plan_gears(model, speeds, 2, False, DpSettings(), stages=preview(t, speeds))
        assert np.array_equal(full.gear, cached.gear)
        assert np.array_equal(full.lockup, cached.lockup)
        assert cached.cost == pytest.approx(full.cost, rel=1e-12)
    # rows the preview has left are forgotten
    for t in np.arange(100.0, 160.0, 0.1):
        preview(t, np.asarray(cycle.speed_at(t + np.arange(31.0)), float))
    assert len(preview.rows) <= 40 * 30 + 30
    assert min(preview.rows) >= round(100.0 * 1e6)
