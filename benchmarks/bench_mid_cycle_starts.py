"""Mid-cycle starts on a grid of start times: the speed error over the first 2 s.

Issue 15 asks that a run started at ``S`` where the trace moves begins on the trace (error
≤ 1 km/h over the first 2 s). This grid starts the ``production`` baseline every 75 s of
each standard cycle (from 25 s, wherever the trace moves at ≥ 1 m/s) and prints, per start,
the largest speed error over its first 2 s [km/h]. Where that exceeds 1 km/h, the same
window of an uninterrupted run from the cycle's beginning is printed beside it: when both
miss alike, the miss is the driver's tracking there (e.g. its lag into a stop), not the
start.

Measured 2026-12-20: 58 starts, one above 1 km/h: UDDS 550 s (10.6 km/h braking at
−1.48 m/s², 2 s before a stop) 1.27 km/h, where the uninterrupted run misses by 1.37 km/h.

~3 min of CPU (``--quick``: UDDS only). Run ``python benchmarks/run.py mid_cycle_starts``.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator

import numpy as np
from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import ClosedLoopRun, run_closed_loop
from ptctrl.units import m_s_to_kmh

CYCLES = ("udds", "wltc", "hwfet", "nedc")
#: Grid of start times: from FIRST_S every STEP_S [s] ...
FIRST_S, STEP_S = 25.0, 75.0
#: ... where the trace moves at least this fast [m/s].
MOVING = 1.0
#: Acceptance: the largest error over the first WINDOW_S [km/h].
LIMIT_KMH, WINDOW_S = 1.0, 2.0


def window_error(run: ClosedLoopRun, t0: float) -> float:
    """Largest |v_ref − v| over ``[t0, t0 + WINDOW_S]`` of the run's own time [km/h]."""
    res = run.run.result
    t = np.asarray(res.t)
    error = m_s_to_kmh(np.asarray(run.cycle.speed_at(t)) - np.asarray(res["vehicle.v"]))
    inside = (t >= t0 - 1e-9) & (t <= t0 + WINDOW_S + 1e-9)
    return float(np.max(np.abs(error[inside])))


def run(quick: bool = False) -> Iterator[Figure]:
    starts, over = 0, 0
    for name in ("udds",) if quick else CYCLES:
        cycle = load_cycle(name)
        for start in np.arange(FIRST_S, cycle.duration - 10.0, STEP_S):
            if float(cycle.speed_at(start)) < MOVING:
                continue
            starts += 1
            trial = run_closed_loop("production", cycle, start=float(start), duration=4.0)
            error = window_error(trial, 0.0)
            tag = f"{name}_{start:g}s"
            yield Figure(f"{tag}_start_error", error, "km/h (max over the first 2 s)")
            if error > LIMIT_KMH:
                over += 1
                whole = run_closed_loop("production", cycle.segment(0.0, start + 5.0))
                yield Figure(
                    f"{tag}_uninterrupted_error",
                    window_error(whole, float(start)),
                    "km/h (same window, run from the cycle's start)",
                )
    yield Figure("starts", starts, "")
    yield Figure("starts_over_1_kmh", over, "")


if __name__ == "__main__":
    for figure in run("--quick" in sys.argv[1:]):
        print(figure.line(), flush=True)
