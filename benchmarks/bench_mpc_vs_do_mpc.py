"""Peer comparison: the same throttle-MPC problem in do-mpc (IPOPT) and in ptctrl.

Equal problem: do-mpc gets ptctrl's discrete model as a ``"discrete"`` do-mpc model —
the augmented, scaled stage map ``X_{k+1} = F(X_k, U_k, P_k)`` of
:mod:`ptctrl.mpc.transcription` (RK4/ROS2 over the reduced powertrain) — with the same
horizon, stage cost ``½‖r‖² + c`` as ``lterm``, terminal cost as ``mterm``, input bounds,
rate limits and soft constraints as nonlinear constraints, state ranges as bounds, and the
stage parameters (gear preview, grade, reference speed) as time-varying parameters. Both
solve the instances recorded in a closed loop (UDDS 18–48 s) from the same warm start.

Figures: solve time per instance (median and p95) for do-mpc (``make_step`` wall time)
and for ptctrl's real-time iteration (RTI/HPIPM, the closed-loop setting) and its
converged IPOPT reference, their ratios, and the relative difference of the optimal costs
(both plans' controls re-simulated on the model: the true cost of what each proposes),
median over the instances where do-mpc's IPOPT converged.

Needs ``pip install ".[bench]"`` (do-mpc). Run ``python benchmarks/run.py mpc_vs_do_mpc``
or this file directly (``--quick``: fewer instances).
"""

from __future__ import annotations

import time
import warnings

import casadi as ca
import numpy as np
from run import Figure

from ptctrl.evaluation.benchmarking import plan_cost, sample_problems, time_solver
from ptctrl.mpc.solvers import make_solver


def _do_mpc(tr):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc
    model = do_mpc.model.Model("discrete", "SX")
    X = model.set_variable("_x", "X", shape=(tr.nX, 1))
    U = model.set_variable("_u", "U", shape=(tr.nU, 1))
    P = model.set_variable("_tvp", "P", shape=(tr.nP, 1))
    Xn, h, r, c = tr.stage(X, U, P)
    model.set_rhs("X", Xn)
    model.set_expression("lterm", 0.5 * ca.sumsqr(r) + c)
    model.set_expression("mterm", 0.5 * ca.sumsqr(tr.terminal(X, P)))
    model.set_expression("h", h)
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = tr.N
    mpc.settings.t_step = tr.problem.sample_time
    mpc.settings.store_full_solution = True
    mpc.settings.nlpsol_opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 200,
        "ipopt.tol": tr.problem.tolerance,
        "ipopt.acceptable_tol": 1e-4,
        "ipopt.acceptable_iter": 3,
    }
    mpc.set_objective(lterm=model.aux["lterm"], mterm=model.aux["mterm"])
    mpc.set_rterm(U=np.zeros(tr.nU))
    mpc.bounds["lower", "_u", "U"] = tr.lbU
    mpc.bounds["upper", "_u", "U"] = np.where(np.isfinite(tr.ubU), tr.ubU, 1e6)
    lo, hi = tr.bounds(np.zeros(tr.nX + tr.nP * (tr.N + 1)))
    mpc.bounds["lower", "_x", "X"] = lo[tr.x_slice(1)]
    mpc.bounds["upper", "_x", "X"] = hi[tr.x_slice(1)]
    for i in range(tr.nh):
        if np.isfinite(tr.ubh[i]):
            mpc.set_nl_cons(f"h{i}_up", model.aux["h"][i], ub=float(tr.ubh[i]))
        if np.isfinite(tr.lbh[i]):
            mpc.set_nl_cons(f"h{i}_lo", -model.aux["h"][i], ub=float(-tr.lbh[i]))
    template = mpc.get_tvp_template()
    current = {"P": np.zeros((tr.N + 1, tr.nP))}

    def tvp_fun(_t):  # type: ignore[no-untyped-def]
        for k in range(tr.N + 1):
            template["_tvp", k, "P"] = current["P"][k]
        return template

    mpc.set_tvp_fun(tvp_fun)
    mpc.setup()
    return mpc, current


def _solve_do_mpc(mpc, current, tr, inst):  # type: ignore[no-untyped-def]
    current["P"] = tr.stage_parameters(inst.p)
    X0 = inst.p[: tr.nX]
    Xg, Ug = tr.unpack(inst.w0)
    for k in range(tr.N + 1):
        mpc.opt_x_num["_x", k, 0, 0, "X"] = Xg[k] / tr.scale
    for k in range(tr.N):
        mpc.opt_x_num["_u", k, 0, "U"] = Ug[k]
    mpc.x0 = X0
    mpc.u0 = Ug[0]
    t0 = time.perf_counter()
    mpc.make_step(X0)
    elapsed = time.perf_counter() - t0
    U = np.array([np.array(mpc.opt_x_num["_u", k, 0, "U"]).ravel() for k in range(tr.N)])
    w = tr.pack(tr.rollout(X0 * tr.scale, U, tr.stage_parameters(inst.p)), U)
    return elapsed, w, bool(mpc.solver_stats["success"])


def run(quick: bool):
    try:
        import do_mpc  # noqa: F401
    except ImportError:
        yield Figure("mpc_vs_do_mpc_skipped_do_mpc_missing", 1, "(pip install '.[bench]')")
        return
    tr, instances = sample_problems(every=30 if quick else 10)
    mpc, current = _do_mpc(tr)
    ref = make_solver(tr, "ipopt")
    d_times, d_costs, d_ok = [], [], []
    for inst in instances:
        t, w, ok = _solve_do_mpc(mpc, current, tr, inst)
        d_times.append(t)
        d_costs.append(plan_cost(tr, ref, w, inst.p))
        d_ok.append(ok)
    d_times, d_costs, d_ok = np.array(d_times), np.array(d_costs), np.array(d_ok)
    rti = time_solver(tr, "rti-hpipm", instances)
    ipopt = time_solver(tr, "ipopt", instances)
    yield Figure("mpc_vs_do_mpc_instances", len(instances), "problems")
    yield Figure("mpc_vs_do_mpc_do_mpc_converged", 100 * float(np.mean(d_ok)), "%")
    yield Figure("mpc_vs_do_mpc_do_mpc_solve_p50", 1e3 * float(np.median(d_times)), "ms")
    yield Figure("mpc_vs_do_mpc_do_mpc_solve_p95", 1e3 * float(np.percentile(d_times, 95)), "ms")
    for name, t in (("ptctrl_rti_hpipm", rti), ("ptctrl_ipopt", ipopt)):
        yield Figure(f"mpc_vs_do_mpc_{name}_solve_p50", 1e3 * float(np.median(t.times_s)), "ms")
        yield Figure(
            f"mpc_vs_do_mpc_{name}_solve_p95", 1e3 * float(np.percentile(t.times_s, 95)), "ms"
        )
        yield Figure(
            f"mpc_vs_do_mpc_speedup_{name}",
            float(np.median(d_times) / np.median(t.times_s)),
            "x (median do-mpc / median ptctrl)",
        )
        both = d_ok & np.isfinite(t.costs) & np.isfinite(d_costs)
        rel = (t.costs[both] - d_costs[both]) / np.abs(d_costs[both])
        yield Figure(
            f"mpc_vs_do_mpc_cost_diff_{name}_median",
            100 * float(np.median(rel)) if rel.size else float("nan"),
            "% (ptctrl - do-mpc) / do-mpc",
        )
        yield Figure(
            f"mpc_vs_do_mpc_cost_within_1pct_{name}",
            100 * float(np.mean(np.abs(rel) <= 0.01)) if rel.size else float("nan"),
            "% of instances",
        )


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv[1:]):
        print(fig.line(), flush=True)
