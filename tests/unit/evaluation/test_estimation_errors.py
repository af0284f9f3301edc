"""The estimator's errors against the plant's truth (ptctrl.evaluation.estimation), on a
synthetic log whose errors are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptctrl.errors import PtctrlError
from ptctrl.evaluation.estimation import DEFAULT_SETTLE_S, estimation_errors
from ptctrl.sim import ClosedLoopResult
from ptctrl.sim.closed_loop import Action
from ptctrl.sim.result import SimulationResult


def _run(t: np.ndarray, true_grade: np.ndarray, est: list[dict | None], v: np.ndarray):
    result = SimulationResult(
        t=t,
        names=("vehicle.grade", "vehicle.v"),
        values=np.column_stack([true_grade, v]),
        modes=tuple({} for _ in t),
        events=(),
        energy=np.zeros((t.size, 4)),
    )
    actions = tuple(Action(info={} if e is None else {"estimate": e}) for e in est)
    return ClosedLoopResult(result, actions, np.zeros(t.size), feedback="sensors")


def _estimate(grade: float, mass: float, v: float) -> dict:
    return {
        "grade": grade,
        "grade_std": 0.01,
        "mass_factor": mass,
        "mass_factor_std": 0.1,
        "variant": "open",  # a non-numeric entry of the log, skipped
        "vehicle.v": v,
        "vehicle.v_std": 0.05,
    }


def test_errors_of_a_known_log() -> None:
    """True grade 4 %, estimate 4 % ± 0.3 % alternating (RMS 0.3 %, max 0.3 %); true
    mass factor 1.2, estimate 1.0 before 30 s (not counted) then 1.2·(1 + 0.02 k/n)
    rising to +2 % (max 2 %, final 2 %); speed off by 0.1 m/s (0.36 km/h)."""
    t = np.arange(0.0, 60.0, 0.1)
    truth = np.full(t.size, math.atan(0.04))
    late = t >= DEFAULT_SETTLE_S
    n = int(late.sum())
    sign = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    grade = np.arctan(0.04 + 0.003 * sign)
    mass = np.where(late, 1.2 * (1 + 0.02 * np.cumsum(late) / n), 1.0)
    v = np.full(t.size, 10.0)
    est = [_estimate(g, m, 10.1) for g, m in zip(grade, mass, strict=True)]
    e = estimation_errors(_run(t, truth, est, v), mass_factor=1.2)
    assert e.settle_s == DEFAULT_SETTLE_S
    assert e.grade_rms_error_percent == pytest.approx(0.3, rel=1e-9)
    assert e.grade_max_error_percent == pytest.approx(0.3, rel=1e-9)
    assert e.mass_max_error_percent == pytest.approx(2.0, rel=1e-9)
    assert e.mass_final_error_percent == pytest.approx(2.0, rel=1e-9)
    assert e.speed_rms_error_kmh == pytest.approx(0.36, rel=1e-9)
    # counted from the start, the 1.0 of the first 30 s is a 16.7 % mass error
    assert estimation_errors(_run(t, truth, est, v), 1.2, 0.0).mass_max_error_percent == (
        pytest.approx(100 * (1 - 1 / 1.2), rel=1e-9)
    )


def test_a_short_run_counts_from_its_start_and_says_so() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    est = [_estimate(0.0, 1.1, 5.0) for _ in t]
    e = estimation_errors(_run(t, np.zeros(t.size), est, np.full(t.size, 5.0)), 1.0)
    assert e.settle_s == 0.0
    assert e.mass_final_error_percent == pytest.approx(10.0)
    with pytest.raises(PtctrlError, match=r"settle_s 20 s: the run ends at 9\.9 s"):
        estimation_errors(_run(t, np.zeros(t.size), est, np.full(t.size, 5.0)), 1.0, 20.0)


def test_a_run_on_truth_has_no_estimates() -> None:
    t = np.arange(0.0, 1.0, 0.1)
    run = _run(t, np.zeros(t.size), [None] * t.size, np.zeros(t.size))
    run = ClosedLoopResult(run.result, run.actions, run.step_time_s, feedback="truth")
    with pytest.raises(PtctrlError, match="run on truth: no estimates to plot or compare"):
        estimation_errors(run)
