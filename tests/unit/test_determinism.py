"""The same closed loop gives the same numbers on every run, with every MPC solver.

Each solver drives a short, moving piece of UDDS (1 s, horizon 5) twice, each time with
a fresh controller, and the KPIs (all but the wall-clock timings) and the trajectories
must agree to 1e-12. IPOPT did not: CasADi's IPOPT interface left the structural zeros of
a sparse user gradient uninitialised, and the same help example gave 12.19 g and 13.55 g
of fuel (now the gradient is dense, ptctrl/mpc/derivatives.py).
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import ClosedLoopRun, run_closed_loop
from ptctrl.mpc.solvers import SOLVERS

#: Solvers whose closed loop takes minutes from an empty compile cache (the full-space SQP
#: builds and compiles its own QP and eigen-decomposition): run twice in the slow selection.
SLOW_SOLVERS = {"sqp-qpoases", "fatrop"}

#: KPIs that measure time (wall or CPU), which no run repeats.
TIMING = {"solve_ms", "step_ms", "step_cpu_ms", "wall_time_s", "real_time_factor"}


def _solver_params() -> list[Any]:
    params = []
    for name in sorted(SOLVERS):
        marks = []
        if name == "fatrop" and not ca.has_nlpsol("fatrop"):
            marks.append(pytest.mark.skip(reason="no FATROP in this CasADi build"))
        if name in SLOW_SOLVERS:
            marks.append(pytest.mark.slow)
        params.append(pytest.param(name, marks=marks, id=name))
    return params


def _run(solver: str) -> ClosedLoopRun:
    # 20-21 s: the car pulls away, so the MPC solves at every sample (no standstill hold)
    cycle = load_cycle("udds").segment(20.0, 1.0)
    return run_closed_loop("throttle-mpc", cycle, options={"solver": solver, "horizon": 5})


def _assert_same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            _assert_same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, float) and isinstance(b, float):
        if math.isnan(a):
            assert math.isnan(b), where
        else:
            assert a == pytest.approx(b, rel=1e-12, abs=1e-12), where
    else:
        assert a == b, where


@pytest.mark.parametrize("solver", _solver_params())
def test_closed_loop_repeats_exactly(solver: str) -> None:
    first, second = _run(solver), _run(solver)
    assert any(a.info.get("mode") == "mpc" for a in first.run.actions), "the MPC never solved"
    kpis = [{k: v for k, v in r.kpis.to_dict().items() if k not in TIMING} for r in (first, second)]
    _assert_same(kpis[0], kpis[1], "kpis")
    for name in ("vehicle.v", "engine.throttle", "brake.command", "engine.fuel_rate"):
        np.testing.assert_allclose(
            second.run.result[name], first.run.result[name], rtol=1e-12, atol=1e-12
        )
    statuses = [[a.info.get("status") for a in r.run.actions] for r in (first, second)]
    assert statuses[0] == statuses[1]
