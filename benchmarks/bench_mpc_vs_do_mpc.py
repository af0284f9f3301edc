"""Peer comparison: the same throttle-MPC problem in do-mpc (IPOPT) and in ptctrl.

Equal problem: do-mpc gets ptctrl's discrete model as a ``"discrete"`` do-mpc model —
the augmented, scaled stage map ``X_{k+1} = F(X_k, U_k, P_k)`` of
:mod:`ptctrl.mpc.transcription` (RK4/ROS2 over the reduced powertrain) — with the same
horizon, stage cost ``½‖r‖² + c`` as ``lterm``, terminal cost as ``mterm``, input bounds,
rate limits and soft constraints as nonlinear constraints, state ranges as bounds, and the
stage parameters (gear preview, grade, reference speed) as time-varying parameters. Both
solve the instances recorded in a closed loop (UDDS 18–48 s) from the same warm start.

do-mpc is given its best settings: the initial guess is declared once before the timed
loop (``set_initial_guess()``; without it do-mpc's first ``make_step`` warns and sleeps
5 s inside the timing) and every instance starts from the same warm start as ptctrl's;
its NLP is compiled to C (``compile_nlp``, its own ``-O1`` build, timed apart and bounded
by :data:`COMPILE_BUDGET_S`; if it does not finish or load, the figure ``do_mpc_compiled``
says 0 and the interpreted NLP is timed); IPOPT runs with ptctrl's IPOPT settings
(tolerances, iteration limit, warm-start barrier parameter).

Two ratios, each labelled with what it compares:

``speedup_same_algorithm``
    ptctrl's IPOPT (compiled exact derivatives) against do-mpc's IPOPT, both run to
    convergence on the same NLP: the implementation difference.
``speedup_rti_vs_converged``
    ptctrl's real-time iteration (one Gauss–Newton QP, HPIPM: the closed-loop setting)
    against do-mpc's converged IPOPT: an *algorithm* difference, not a like-for-like
    solver comparison.

Cost gap: the relative difference of the optimal costs (each plan's controls re-simulated
on the model: the true cost of what each proposes), median over the instances where both
converged; the instances where either did not converge are counted separately.
Solve times are wall time per instance (the solvers are single-threaded; the CPU time of
the do-mpc loop is printed beside it, so a loaded machine does not read as a slow solver).

Needs ``pip install ".[bench]"`` (do-mpc). Run ``python benchmarks/run.py mpc_vs_do_mpc``
or this file directly (``--quick``: fewer instances).
"""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
from run import Figure

from ptctrl.evaluation.benchmarking import plan_cost, sample_problems, time_solver
from ptctrl.mpc.solvers import make_solver


def _do_mpc(tr, ipopt_options, compile_budget_s):  # type: ignore[no-untyped-def]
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
    # ptctrl's IPOPT settings, as given to its own solver (no derivative functions)
    mpc.settings.nlpsol_opts = {
        k: v for k, v in ipopt_options.items() if k.startswith("ipopt.") or k == "print_time"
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
    mpc.set_initial_guess()  # declared once; each instance then sets its own warm start
    compiled, compile_s = _compile(mpc, compile_budget_s)
    return mpc, current, compiled, compile_s


#: Wall-time budget of do-mpc's NLP compilation [s]. Its ``-O1`` build of this NLP (the
#: whole problem with its exact Hessian in one C file) ran over 14 CPU minutes at 7.5 GB
#: resident on the 2-core machine without finishing, so it is bounded; past the budget the
#: interpreted NLP is timed and the figures say so.
COMPILE_BUDGET_S = 300.0


def _compile(mpc, budget_s: float):  # type: ignore[no-untyped-def]
    """do-mpc's own NLP compilation (its command, ``gcc -fPIC -shared -O1``) in a temporary
    folder, stopped after ``budget_s``; returns ``(compiled, seconds)``."""
    cwd = os.getcwd()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        lib = str(Path(tmp) / "nlp.so")
        command = f"timeout {budget_s:.0f} gcc -fPIC -shared -O1 nlp.c -o {lib}"
        os.chdir(tmp)
        try:
            mpc.compile_nlp(overwrite=True, cname="nlp.c", libname=lib, compiler_command=command)
        except Exception:  # no library (timed out) or it does not load: interpreted NLP
            return False, time.perf_counter() - t0
        finally:
            os.chdir(cwd)
    return True, time.perf_counter() - t0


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
    ref = make_solver(tr, "ipopt")
    mpc, current, compiled, compile_s = _do_mpc(tr, ref.options, COMPILE_BUDGET_S)
    d_times, d_costs, d_ok = [], [], []
    cpu0 = time.process_time()
    for inst in instances:
        t, w, ok = _solve_do_mpc(mpc, current, tr, inst)
        d_times.append(t)
        d_costs.append(plan_cost(tr, ref, w, inst.p))
        d_ok.append(ok)
    d_cpu = (time.process_time() - cpu0) / max(len(instances), 1)
    d_times, d_costs, d_ok = np.array(d_times), np.array(d_costs), np.array(d_ok)
    rti = time_solver(tr, "rti-hpipm", instances)
    ipopt = time_solver(tr, "ipopt", instances)
    yield Figure("mpc_vs_do_mpc_instances", len(instances), "problems")
    yield Figure(
        "mpc_vs_do_mpc_do_mpc_compiled",
        int(compiled),
        f"(1: do-mpc's compile_nlp; 0: not within {COMPILE_BUDGET_S:.0f} s, interpreted NLP)",
    )
    yield Figure("mpc_vs_do_mpc_do_mpc_compile", compile_s, "s wall (not in the solve times)")
    yield Figure("mpc_vs_do_mpc_do_mpc_converged", int(np.sum(d_ok)), "instances")
    yield Figure("mpc_vs_do_mpc_do_mpc_not_converged", int(np.sum(~d_ok)), "instances")
    yield Figure("mpc_vs_do_mpc_do_mpc_solve_p50", 1e3 * float(np.median(d_times)), "ms wall")
    yield Figure(
        "mpc_vs_do_mpc_do_mpc_solve_p95", 1e3 * float(np.percentile(d_times, 95)), "ms wall"
    )
    yield Figure(
        "mpc_vs_do_mpc_do_mpc_cpu_mean", 1e3 * d_cpu, "ms CPU per instance (with the cost check)"
    )
    labels = {
        "ptctrl_ipopt": (
            "same_algorithm",
            "x (median do-mpc IPOPT / median ptctrl IPOPT: both converged IPOPT, same NLP)",
        ),
        "ptctrl_rti_hpipm": (
            "rti_vs_converged",
            "x (median do-mpc IPOPT / median ptctrl RTI: one QP against a converged NLP, "
            "an algorithm difference)",
        ),
    }
    for name, t in (("ptctrl_ipopt", ipopt), ("ptctrl_rti_hpipm", rti)):
        tag, label = labels[name]
        yield Figure(
            f"mpc_vs_do_mpc_{name}_solve_p50", 1e3 * float(np.median(t.times_s)), "ms wall"
        )
        yield Figure(
            f"mpc_vs_do_mpc_{name}_solve_p95", 1e3 * float(np.percentile(t.times_s, 95)), "ms wall"
        )
        yield Figure(f"mpc_vs_do_mpc_{name}_not_converged", int(np.sum(~t.success)), "instances")
        yield Figure(
            f"mpc_vs_do_mpc_speedup_{tag}", float(np.median(d_times) / np.median(t.times_s)), label
        )
        both = d_ok & t.success & np.isfinite(t.costs) & np.isfinite(d_costs)
        rel = (t.costs[both] - d_costs[both]) / np.abs(d_costs[both])
        yield Figure(
            f"mpc_vs_do_mpc_cost_compared_{name}", int(np.sum(both)), "instances (both converged)"
        )
        yield Figure(
            f"mpc_vs_do_mpc_cost_diff_{name}_median",
            100 * float(np.median(rel)) if rel.size else float("nan"),
            "% (ptctrl - do-mpc) / do-mpc, both converged",
        )
        yield Figure(
            f"mpc_vs_do_mpc_cost_within_1pct_{name}",
            100 * float(np.mean(np.abs(rel) <= 0.01)) if rel.size else float("nan"),
            "% of the instances both converged",
        )


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv[1:]):
        print(fig.line(), flush=True)
