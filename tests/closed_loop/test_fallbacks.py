"""Solver failures never crash the closed loop: they fall back and are counted."""

from __future__ import annotations

import pytest

from ptctrl.cycles import DriveCycle
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.solvers import SolveResult
from ptctrl.mpc.throttle_mpc import ThrottleMpc
from ptctrl.powertrain import default_parameters, run_cycle

pytestmark = pytest.mark.integration


def _launch() -> DriveCycle:
    return DriveCycle.from_arrays("launch", [0.0, 0.5, 4.0], [0.0, 0.0, 15.0])


def test_iteration_limit_zero_falls_back_to_the_driver_and_is_counted():
    run = run_closed_loop(
        "throttle-mpc", _launch(), options={"solver": "sqp-gn-hpipm", "max_iter": 0}
    )
    infos = [a.info for a in run.run.actions if a.info.get("mode") == "mpc"]
    assert infos, "the MPC never ran"
    assert all(not i["success"] and i["fallback"] == "driver" for i in infos)
    assert run.kpis.fallbacks == len(infos)
    assert run.kpis.fallbacks_by_kind["driver"] == len(infos)
    assert run.kpis.speed_max_error_kmh < 5.0  # the driver still drives


def test_ipopt_iteration_limit_one_falls_back():
    cycle = _launch()
    problem = MpcProblem(solver="ipopt", max_iter=1, horizon=5, solver_options={"jit": False})
    ctrl = ThrottleMpc(cycle, problem)
    run = run_cycle(cycle, controller=ctrl, dt=problem.sample_time)
    infos = [a.info for a in run.run.actions if a.info.get("mode") == "mpc"]
    assert infos
    assert all(not i["success"] for i in infos)
    assert sum(ctrl.fallbacks.values()) == len(infos)


def test_intermittent_failures_use_the_shifted_previous_plan():
    cycle = _launch()
    ctrl = ThrottleMpc(cycle, MpcProblem(), params=default_parameters())
    solver = ctrl.receding_horizon.variant("open").solver
    original = solver.solve
    calls = {"n": 0}

    def flaky(w0, p, lam_g0=None):
        calls["n"] += 1
        res = original(w0, p, lam_g0)
        if calls["n"] > 8 and calls["n"] % 3 == 0:  # every third solve fails
            return SolveResult(res.w, float("inf"), False, "forced failure", 0, 0.0)
        return res

    solver.solve = flaky  # type: ignore[method-assign]
    run = run_cycle(cycle, controller=ctrl, dt=0.1)
    kinds = [a.info.get("fallback") for a in run.run.actions if a.info.get("mode") == "mpc"]
    assert kinds.count("plan") >= 3
    assert ctrl.fallbacks["plan"] == kinds.count("plan")
    assert run.kpis.speed_max_error_kmh < 3.0
