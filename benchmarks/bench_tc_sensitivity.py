"""Torque converter sensitivity study (thesis §3.2): batched trims against a Python loop.

Figures: wall time of the full sensitivity study of
:func:`ptctrl.analysis.converter_sensitivity` (6 parameters × 6 levels × 96 speed ratios,
both stator modes, retries and the coupling-point refinement) with a warm cache
(``tc_sensitivity_wall_time``) and including the one-time set-up of the plant, the trim
problems and the mapped solvers (``tc_sensitivity_wall_time_with_compile``), the number of
steady states, and the ratio against a baseline that solves the same points one by one in
a Python loop of :meth:`TrimProblem.solve`, and one of ``scipy.optimize.fsolve`` on the
plant's residual (both timed on a subset of 80 trims, extrapolated per point).

Run ``python benchmarks/run.py tc_sensitivity`` (or this file directly).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from run import Figure, best_of
from scipy.optimize import fsolve

from ptctrl.analysis import converter_sensitivity
from ptctrl.powertrain.converter_steady_state import (
    PUMP_SPEED,
    TURBINE_SPEED,
    clear_trim_cache,
    trim_batch,
)


def _jobs(n_speed_ratios: int) -> list[tuple[Any, dict[str, float], np.ndarray, np.ndarray]]:
    """Nominal-converter trims of both modes with their closed-form initial guesses."""
    batch = trim_batch()
    p = batch.parameter_vector()
    sr = np.linspace(0.0, 0.95, n_speed_ratios)
    w_p = np.full(sr.size, 200.0)
    P = np.repeat(p[:, None], sr.size, axis=1)
    jobs = []
    for mode, problem in batch.problems.items():
        guess, _ = batch.closed_form_guess(mode, sr, w_p, P)
        for j in range(sr.size):
            values = {PUMP_SPEED: 200.0, TURBINE_SPEED: 200.0 * sr[j]}
            jobs.append((problem, values, guess[:, j], p))
    return jobs


def _baseline_trim_solve(jobs: list) -> float:
    """Seconds per steady state of a Python loop of ``TrimProblem.solve``."""

    def loop() -> None:
        for problem, values, guess, p in jobs:
            problem.solve(values, p, dict(zip(problem.unknown_names, guess, strict=True)))

    return best_of(loop, repeat=2) / len(jobs)


def _baseline_fsolve(jobs: list) -> float:
    """Seconds per steady state of a Python loop of ``scipy.optimize.fsolve`` on the
    plant's residual (finite-difference Jacobian, the same initial guesses)."""

    def loop() -> None:
        for problem, values, guess, p in jobs:
            q = problem.held_vector(values)
            residual = problem.residual

            def fun(
                w: np.ndarray, q: np.ndarray = q, p: np.ndarray = p, residual: Any = residual
            ) -> np.ndarray:
                return np.asarray(residual(w, q, p)).ravel()

            fsolve(fun, guess, xtol=1e-12)

    return best_of(loop, repeat=2) / len(jobs)


def run(quick: bool):
    clear_trim_cache()
    t0 = time.perf_counter()
    result = converter_sensitivity()
    t_cold = time.perf_counter() - t0
    t_warm = best_of(converter_sensitivity, repeat=1 if quick else 3)
    n_cases = len(result.parameters) * len(result.levels)
    n_sr = result.speed_ratio.size
    n_points = n_cases * n_sr * 2  # both stator modes
    yield Figure("tc_sensitivity_wall_time", t_warm, "s")
    yield Figure("tc_sensitivity_wall_time_with_compile", t_cold, "s")
    yield Figure("tc_sensitivity_compile_time", max(t_cold - t_warm, 0.0), "s")
    yield Figure("tc_sensitivity_cases", n_cases, "cases")
    yield Figure("tc_sensitivity_speed_ratios", n_sr, "points per case")
    yield Figure("tc_sensitivity_points", n_points, "steady states (cases x SR x 2 modes)")
    yield Figure("tc_sensitivity_solved_points", result.solved_points, "trims incl. retries")
    yield Figure("tc_sensitivity_batched_calls", result.batched_calls, "calls")
    jobs = _jobs(10 if quick else 40)
    for name, per_point in (
        ("trim_solve_loop", _baseline_trim_solve(jobs)),
        ("fsolve_loop", _baseline_fsolve(jobs)),
    ):
        baseline = per_point * n_points
        yield Figure(f"tc_sensitivity_baseline_{name}_per_point", per_point * 1e3, "ms")
        yield Figure(
            f"tc_sensitivity_baseline_{name}_wall_time", baseline, "s (extrapolated to all points)"
        )
        yield Figure(f"tc_sensitivity_speedup_vs_{name}", baseline / t_warm, "x")


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv[1:]):
        print(fig.line(), flush=True)
