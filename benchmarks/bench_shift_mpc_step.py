"""Shift-MPC step time in CPU time next to wall time, in a closed loop on UDDS.

The shift MPC (``shift-mpc`` of :data:`ptctrl.evaluation.registry.CONTROLLERS`, default
settings: the quasi-static 30 s gear plan and one real-time iteration of the throttle-MPC
problem per 0.1 s sample) drives UDDS 0–300 s (``--quick``: 20–80 s) on the mean-value
plant. Each ``controller.step`` call is timed twice: in process CPU time
(:func:`time.process_time`, which a loaded machine does not inflate: the 2-core reference
machine is shared) and in wall time (:func:`time.perf_counter`). Figures: p50/p95/p99/max
of both [ms], and the share of the CPU time spent in the throttle-MPC solve (its wall time
as reported in ``Action.info``). Issue 15 asks for p50 ≤ 5 ms and p99 ≤ 20 ms CPU.

Run ``python benchmarks/run.py shift_mpc_step`` (or this file directly; ``--quick``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.registry import ControllerContext, register_controller, shift_mpc
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.sim import Controller
from ptctrl.sim.closed_loop import Action

SEGMENT = (0.0, 300.0)
QUICK = (20.0, 80.0)
NAME = "shift-mpc-timed"


class TimedController:
    """A controller whose every ``step`` is timed in CPU and wall time."""

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.cpu_s: list[float] = []
        self.wall_s: list[float] = []
        self.solve_s: list[float] = []

    @property
    def measurements(self) -> tuple[str, ...]:
        return tuple(self.inner.measurements)

    def reset(self, t0: float) -> None:
        self.inner.reset(t0)

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        c0, w0 = time.process_time(), time.perf_counter()
        action = self.inner.step(t, y)
        self.wall_s.append(time.perf_counter() - w0)
        self.cpu_s.append(time.process_time() - c0)
        self.solve_s.append(float(action.info.get("mpc_solve_time_s", 0.0)))
        return action


def _percentiles(name: str, seconds: list[float]):
    ms = 1e3 * np.asarray(seconds, float)
    for key, q in (("p50", 50), ("p95", 95), ("p99", 99)):
        yield Figure(f"{name}_{key}", float(np.percentile(ms, q)), "ms")
    yield Figure(f"{name}_max", float(np.max(ms)), "ms")


def run(quick: bool):
    timed: dict[str, Any] = {}

    def factory(ctx: ControllerContext) -> Controller:
        timed["ctrl"] = TimedController(shift_mpc(ctx))
        return timed["ctrl"]

    register_controller(NAME, factory)
    cycle = load_cycle("udds").segment(*(QUICK if quick else SEGMENT))
    run_closed_loop(NAME, cycle)
    ctrl: TimedController = timed["ctrl"]
    yield Figure("shift_mpc_steps", len(ctrl.cpu_s), "steps")
    yield from _percentiles("shift_mpc_step_cpu", ctrl.cpu_s)
    yield from _percentiles("shift_mpc_step_wall", ctrl.wall_s)
    share = float(np.sum(ctrl.solve_s) / max(np.sum(ctrl.wall_s), 1e-12))
    yield Figure("shift_mpc_solve_share_of_wall", 100.0 * share, "%")


if __name__ == "__main__":
    for fig in run("--quick" in sys.argv[1:]):
        print(fig.line(), flush=True)
