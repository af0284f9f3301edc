"""Solver benchmarks on the throttle-MPC problem: sampled problem instances and timings.

:func:`sample_problems` drives a closed loop with the real-time iteration and records the
problem the MPC solved at every sample (the measured initial state and stage parameters,
and the warm start from the shifted previous solution), through the solve observers of
the MPC's :class:`~ptctrl.mpc.receding_horizon.RecedingHorizon`. :func:`time_solver` then solves
every recorded instance with any solver of :data:`ptctrl.mpc.solvers.SOLVERS`, from the
same warm start, and reports times and optimal costs — equal problems, so the costs of
converged solvers must agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.evaluation.kpi import percentiles_ms
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.solvers import make_solver
from ptctrl.mpc.throttle_mpc import ThrottleMpc
from ptctrl.mpc.transcription import Transcription

__all__ = ["Instance", "SolverTiming", "sample_problems", "time_solver"]


@dataclass(frozen=True)
class Instance:
    """One recorded MPC problem: warm start ``w0``, parameters ``p``, multipliers ``lam0``."""

    t: float
    w0: np.ndarray
    p: np.ndarray
    lam0: np.ndarray | None


@dataclass(frozen=True)
class SolverTiming:
    """Times [s], costs and successes of one solver over the instances."""

    solver: str
    times_s: np.ndarray
    costs: np.ndarray
    success: np.ndarray
    w: tuple[np.ndarray, ...]

    def percentiles_ms(self) -> dict[str, float]:
        return percentiles_ms(self.times_s)


def sample_problems(
    cycle: DriveCycle | None = None,
    *,
    problem: MpcProblem | None = None,
    every: int = 1,
) -> tuple[Transcription, list[Instance]]:
    """Closed loop with ``problem`` (default RTI/HPIPM) on ``cycle`` (default UDDS 18–48 s,
    the first launch and hill); every ``every``-th solve is recorded."""
    from ptctrl.powertrain import run_cycle

    cycle = cycle or load_cycle("udds").segment(18.0, 30.0)
    problem = problem or MpcProblem()
    ctrl = ThrottleMpc(cycle, problem)
    horizon = ctrl.receding_horizon
    instances: list[Instance] = []
    count = {"n": 0}

    def record(variant: str, w0: np.ndarray, p: np.ndarray, lam_g0: np.ndarray | None) -> None:
        if variant != "open":  # the instances are problems of the open-converter model
            return
        count["n"] += 1
        if count["n"] % every == 0:
            instances.append(
                Instance(
                    float(len(instances)),
                    np.array(w0, float),
                    np.array(p, float),
                    None if lam_g0 is None else np.array(lam_g0, float),
                )
            )

    horizon.observers.append(record)
    run_cycle(cycle, controller=ctrl, dt=problem.sample_time)
    return horizon.variant("open").tr, instances


def plan_cost(tr: Transcription, solver: object, w: np.ndarray, p: np.ndarray) -> float:
    """Cost of the plan's controls applied to the model from the instance's initial state
    (the states re-simulated): the true cost of what a solver proposes, also for an RTI
    iterate whose states are only a linearised prediction."""
    X0 = p[: tr.nX] * tr.scale
    _, U = tr.unpack(w)
    P = tr.stage_parameters(p)
    return float(solver.cost(tr.pack(tr.rollout(X0, U, P), U), p))  # type: ignore[attr-defined]


def time_solver(
    tr: Transcription, name: str, instances: list[Instance], *, repeats: int = 1
) -> SolverTiming:
    """Solve every instance with solver ``name`` (fastest of ``repeats`` calls each)."""
    solver = make_solver(tr, name)
    if hasattr(solver, "report_cost"):
        solver.report_cost = True
    times, costs, ok, ws = [], [], [], []
    for inst in instances:
        best = None
        for _ in range(repeats):
            res = solver.solve(inst.w0, inst.p, inst.lam0)
            if best is None or res.solve_time_s < best.solve_time_s:
                best = res
        assert best is not None
        times.append(best.solve_time_s)
        costs.append(plan_cost(tr, solver, best.w, inst.p))
        ok.append(best.success)
        ws.append(best.w)
    return SolverTiming(name, np.array(times), np.array(costs), np.array(ok), tuple(ws))
