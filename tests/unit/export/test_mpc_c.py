"""The exported MPC step (ptctrl.export.mpc_c) and its QP solver (ptctrl.export.dense_qp,
templates/ptctrl_qp.c): the QP solver meets the KKT conditions, the C solver is the Python
algorithm, the exported step is the real-time iteration's step, and the generated C
reproduces the Python step on recorded closed-loop states.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ptctrl.errors import PtctrlError
from ptctrl.export.dense_qp import solve_dense_qp
from ptctrl.export.mpc_c import RtiStep, build_exported, export_mpc, write_qp_solver

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


def test_shift_mpc_is_refused_with_one_line():
    with pytest.raises(PtctrlError, match="only throttle-mpc is exported"):
        export_mpc("unused", controller="shift-mpc")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ptctrl",
            "export",
            "mpc",
            "--controller",
            "shift-mpc",
            "--out",
            "x",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1
    assert len(proc.stderr.strip().splitlines()) == 1


def _random_qp(seed: int, n: int = 12, m: int = 8) -> tuple[np.ndarray, ...]:
    """A strictly convex QP with two-sided, one-sided and absent rows and bounds, some
    zeros in A (the solver skips them), and a minimiser outside the box (active sides)."""
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    H = M @ M.T / n + 0.1 * np.eye(n)
    g = 3.0 * rng.normal(size=n)
    A = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.6)
    lba = np.where(rng.random(m) < 0.3, -np.inf, -rng.random(m))
    uba = np.where(rng.random(m) < 0.3, np.inf, rng.random(m))
    lbx = np.where(rng.random(n) < 0.2, -np.inf, -1.0)
    ubx = np.where(rng.random(n) < 0.5, np.inf, 0.5)
    return H, g, A, lba, uba, lbx, ubx


@pytest.mark.parametrize("seed", range(6))
def test_dense_qp_meets_the_kkt_conditions(seed):
    H, g, A, lba, uba, lbx, ubx = _random_qp(seed)
    r = solve_dense_qp(H, g, A, lba, uba, lbx, ubx)
    assert r.converged, r.iterations
    x, la, lx = r.x, r.lam_a, r.lam_x
    Ax = A @ x
    # stationarity and feasibility to the solver's tolerances (1e-12 residual)
    assert np.max(np.abs(H @ x + g + A.T @ la + lx)) <= 1e-10
    assert np.all(Ax >= lba - 1e-10)
    assert np.all(Ax <= uba + 1e-10)
    assert np.all(x >= lbx - 1e-10)
    assert np.all(x <= ubx + 1e-10)
    # complementarity: a multiplier only on a side that is active (its sign says which)
    for val, lam, lo, hi in ((Ax, la, lba, uba), (x, lx, lbx, ubx)):
        assert np.all(np.maximum(lam, 0) * np.minimum(hi - val, 1e3) <= 1e-10)
        assert np.all(np.maximum(-lam, 0) * np.minimum(val - lo, 1e3) <= 1e-10)
    assert np.any(np.abs(lx) > 1e-3) or np.any(np.abs(la) > 1e-3)  # constraints bite


_QP_MAIN = r"""
#include <stdio.h>
#include "ptctrl_qp.h"
static double H[400], g[20], A[400], lba[20], uba[20], lbx[20], ubx[20], x[20], la[20], lx[20];
static double work[PTCTRL_QP_WORK_DOUBLES(20, 20)];
static int iwork[PTCTRL_QP_WORK_INTS(20, 20)];
static void rd(double* v, int k) { for (int i = 0; i < k; ++i) scanf("%lf", &v[i]); }
int main(void) {
  int n, m, it;
  while (scanf("%d %d", &n, &m) == 2) {
    rd(H, n * n); rd(g, n); rd(A, m * n); rd(lba, m); rd(uba, m); rd(lbx, n); rd(ubx, n);
    int flag = ptctrl_qp_solve(n, m, H, g, A, lba, uba, lbx, ubx, x, la, lx, &it, work, iwork);
    printf("%d %d", flag, it);
    for (int i = 0; i < n; ++i) printf(" %.17g", x[i]);
    for (int i = 0; i < m; ++i) printf(" %.17g", la[i]);
    for (int i = 0; i < n; ++i) printf(" %.17g", lx[i]);
    printf("\n");
  }
  return 0;
}
"""


def _c_text(v: np.ndarray) -> str:
    return " ".join("inf" if x == np.inf else "-inf" if x == -np.inf else repr(float(x)) for x in v)


@needs_cc
def test_c_qp_solver_is_the_python_algorithm(tmp_path: Path):
    """templates/ptctrl_qp.c and dense_qp.solve_dense_qp on the same QPs: the same
    iteration count and the same solution and multipliers to rounding (1e-9)."""
    write_qp_solver(tmp_path)
    (tmp_path / "main.c").write_text(_QP_MAIN)
    subprocess.run(
        ["cc", "-O2", "main.c", "ptctrl_qp.c", "-lm", "-o", "qp"], cwd=tmp_path, check=True
    )
    qps = [_random_qp(seed) for seed in range(6)]
    lines = []
    for H, g, A, lba, uba, lbx, ubx in qps:
        parts = [H.ravel(order="F"), g, A.ravel(order="F"), lba, uba, lbx, ubx]
        lines.append(f"{g.size} {A.shape[0]} " + " ".join(_c_text(p) for p in parts))
    proc = subprocess.run(
        [str(tmp_path / "qp")], input="\n".join(lines) + "\n", capture_output=True, text=True
    )
    rows = proc.stdout.splitlines()
    assert len(rows) == len(qps)
    for row, qp in zip(rows, qps, strict=True):
        vals = row.split()
        r = solve_dense_qp(*qp)
        assert int(vals[0]) == 0
        assert int(vals[1]) == r.iterations
        c = np.array(vals[2:], float)
        py = np.concatenate([r.x, r.lam_a, r.lam_x])
        assert np.max(np.abs(c - py)) <= 1e-9


def _record(start: float, duration: float) -> tuple[list, Any]:
    """(variant, w0, p, lam) of every throttle-MPC solve of a closed loop on UDDS."""
    import ptctrl.evaluation.runner as runner
    from ptctrl.cycles import load_cycle

    records: list = []
    made: dict = {}
    make = runner.make_controller

    def recording(name, ctx):
        ctrl: Any = make(name, ctx)
        ctrl.receding_horizon.observers.append(
            lambda v, w0, p, lam: records.append((v, w0.copy(), p.copy(), lam))
        )
        made["ctrl"] = ctrl
        return ctrl

    runner.make_controller = recording
    try:
        runner.run_closed_loop("throttle-mpc", load_cycle("udds"), start=start, duration=duration)
    finally:
        runner.make_controller = make
    return records, made["ctrl"].receding_horizon


@pytest.mark.slow
def test_exported_step_is_the_rti_step_of_rti_hpipm():
    """The step (condensed QP, interior point) against rti-hpipm's sparse RTI step on
    states recorded from a closed loop (UDDS from 30 s, 2 s): the same QP, so the same
    new iterate to the two solvers' tolerances. Measured: 7.9e-7 on the scaled iterate
    over 23 steps (O(1) entries; HPIPM stops at its own tolerance); bound 1e-5.
    Slow: about 6 s (recording the closed loop, compiling the step's function once)."""
    records, rh = _record(30.0, 2.0)
    assert len(records) >= 15
    # one step per variant (built once: building one generates and compiles its function)
    steps = {v: RtiStep(rh.variant(v).tr) for v in {r[0] for r in records}}
    worst = 0.0
    for v, w0, p, lam in records:
        var = rh.variant(v)
        tr = var.tr
        step = steps[v]
        ref = var.solver.solve(w0, p, lam)
        assert ref.success
        _pedals, w, _ = step.step(p[: tr.nX], tr.stage_parameters(p), w0)
        assert step.last is not None
        assert step.last.converged
        worst = max(worst, float(np.max(np.abs(w - ref.w))))
    assert worst <= 1e-5, worst


@needs_cc
@pytest.mark.slow
def test_generated_c_matches_the_python_step_over_1000_recorded_steps(tmp_path: Path):
    """Build the export with cc -O2 *.c -lm, replay >= 1000 closed-loop steps (UDDS from
    30 s, 140 s) through its harness, compare every output (pedals, iterate, multipliers)
    with RtiStep's: relative difference <= 1e-6 (absolute floor 1e-6 for entries near 0);
    every C step converged (return 0); the static memory the C reports is the header's.
    Measured: 0 on every output of 1034 steps (the NumPy QP and the update run in the C's
    order of operations); before, 5 steps whose condensed QP's curvature spans 1e14 (the
    open-converter map's derivative up to -3953 per sample along the stator speed,
    amplified through the horizon) differed by up to 4.9e-3 relative.
    Slow: about 2.5 min on the shared 2-core machine (the export's cc -O2 build ~50 s, the
    Python step ~60 ms with its function compiled)."""
    records, rh = _record(30.0, 140.0)
    assert len(records) >= 1000
    exp = export_mpc(tmp_path / "mpc")
    exe = build_exported(exp.directory)
    # one step per variant (built once: building one generates and compiles its function)
    steps = {v: RtiStep(rh.variant(v).tr) for v in {r[0] for r in records}}
    lines, refs = [], []
    for v, w0, p, _ in records:
        tr = rh.variant(v).tr
        step = steps[v]
        P = np.asarray(tr.stage_parameters(p), float)
        lam0 = np.zeros(tr.N * tr.nh)
        inputs = np.concatenate([p[: tr.nX], P.ravel(), w0, lam0])
        lines.append(("1 " if v == "locked" else "0 ") + " ".join(repr(float(x)) for x in inputs))
        refs.append(np.concatenate(step.step(p[: tr.nX], P, w0)))
    data = tmp_path / "in.txt"
    data.write_text("\n".join(lines) + "\n")
    proc = subprocess.run([str(exe), str(data)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "returned" not in proc.stderr, proc.stderr
    # the header's memory figures are the C's sizeof of its static arrays
    static = int(proc.stderr.split("static_memory_bytes")[1].split()[0])
    assert static == sum(sz["static_bytes"] for sz in exp.sizes.values())
    rows = proc.stdout.splitlines()
    assert len(rows) == len(refs)
    worst = 0.0
    for row, ref in zip(rows, refs, strict=True):
        c = np.array(row.split(), float)
        worst = max(worst, float(np.max(np.abs(c - ref) / np.maximum(np.abs(ref), 1e-6))))
    assert worst <= 1e-6, worst
