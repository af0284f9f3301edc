"""Throttle-MPC step time per solver on recorded closed-loop problem instances.

A real-time-iteration closed loop on UDDS 18–48 s (the first launch and hill) records the
problem of every sample (measured state, cycle preview, gear preview, warm start from the
shifted previous solution); each solver then solves the recorded instances from the same
warm start (:mod:`ptctrl.evaluation.benchmarking`). Figures per solver: solve-time p50/p95/p99/max
[ms], the share of successful solves, and the median relative difference of the plan's
cost (controls re-simulated on the model) from the best cost any solver found for the
instance. The sample period is 100 ms; compiled code is cached after the first run.

Run ``python benchmarks/run.py mpc_step`` (or this file directly; ``--quick``: RTI solvers
and every 5th instance only).
"""

from __future__ import annotations

import numpy as np
from run import Figure

from ptctrl.evaluation.benchmarking import sample_problems, time_solver

RTI = ("rti-hpipm", "rti-qpoases", "rti-osqp")
FULL = ("sqp-gn-hpipm", "ipopt", "sqp-qpoases", "fatrop")


def run(quick: bool):
    tr, instances = sample_problems(every=5 if quick else 1)
    if not quick:
        instances = instances[::3]  # the NLP solvers take up to seconds per instance
    names = RTI if quick else RTI + FULL
    timings = {}
    for name in names:
        try:
            timings[name] = time_solver(tr, name, instances)
        except RuntimeError as exc:  # a plug-in refusing the problem: report, go on
            print(f"# {name}: {str(exc).splitlines()[0][:120]}")
    costs = np.array([t.costs for t in timings.values()])
    best = np.nanmin(np.where(np.isfinite(costs), costs, np.nan), axis=0)
    yield Figure("mpc_step_instances", len(instances), "problems")
    for name, t in timings.items():
        pct = t.percentiles_ms()
        for key in ("p50", "p95", "p99", "max"):
            yield Figure(f"mpc_step_{name}_{key}", pct[key], "ms")
        yield Figure(f"mpc_step_{name}_success", 100 * float(np.mean(t.success)), "%")
        rel = (t.costs - best) / np.abs(best)
        yield Figure(f"mpc_step_{name}_cost_above_best_median", 100 * float(np.median(rel)), "%")
    fastest = min(timings, key=lambda n: timings[n].percentiles_ms()["p50"])
    yield Figure(f"mpc_step_fastest_is_{fastest}", timings[fastest].percentiles_ms()["p50"], "ms")


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv[1:]):
        print(fig.line(), flush=True)
