"""The exported throttle-MPC step in C against the same step in Python and against the
closed loop's default ``rti-hpipm``, on states recorded from a closed loop.

Records (variant, X0, P, warm start) of every solve of a throttle-MPC closed loop on UDDS
from 30 s (140 s, for >= 1000 solves: 110 s gave 952; ``--quick``: 10 s), exports and
builds the C
(``ptctrl export mpc``, ``cc -O2 *.c -lm``), replays the records through the harness
(each step timed best of 3, wall, ``CLOCK_MONOTONIC``; and the whole replay's CPU time
per step), and times in the same run:

- the Python step (:class:`ptctrl.export.mpc_c.RtiStep`: the generated function compiled
  by CasADi's JIT, the identical interior-point QP in NumPy), wall and CPU
  (``time.process_time``); the same with the function in CasADi's virtual machine
  (``jit=False``) on every 10th record;
- ``rti-hpipm``'s step (the closed loop's default; compiled CasADi + HPIPM), wall and CPU;
- the C QP solver alone (``ptctrl_qp.c``, ``-O2``) on the same steps' QPs (each best of
  3), so the C step's time splits into QP and generated linearisation/condensing.

Figures: C p50/p99 wall, C mean CPU per step, static memory, Python p50/p99 wall and CPU,
the ratios Python/C and rti-hpipm/C (p50 and p99 wall), the largest relative difference
C vs Python over every output (absolute floor 1e-6), the largest difference of the new
iterate from rti-hpipm's (scaled), the QP's iterations (max), failed C steps.

Run ``python benchmarks/run.py mpc_c [--quick]`` or this file (``--duration S``). The
export's build takes about 1.5 min (CasADi-generated sources of ~4 MB).
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from run import Figure


def _record(start: float, duration: float) -> tuple[list, Any]:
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


_QP_TIMER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ptctrl_qp.h"
/* one QP per line: n m H[n*n] g[n] A[m*n] lba[m] uba[m] lbx[n] ubx[n] (column-major);
 * prints per QP: iterations, best-of-3 wall time [us] */
#define NMAX 128
#define MMAX 160
static double H[NMAX * NMAX], g[NMAX], A[MMAX * NMAX], lba[MMAX], uba[MMAX], lbx[NMAX],
    ubx[NMAX], x[NMAX], la[MMAX], lx[NMAX];
static double work[PTCTRL_QP_WORK_DOUBLES(NMAX, MMAX)];
static int iwork[PTCTRL_QP_WORK_INTS(NMAX, MMAX)];
static int rd(double* v, int k) {
  for (int i = 0; i < k; ++i) if (scanf("%lf", &v[i]) != 1) return 0;
  return 1;
}
int main(void) {
  int n, m, it = 0;
  while (scanf("%d %d", &n, &m) == 2 && n <= NMAX && m <= MMAX) {
    if (!(rd(H, n * n) && rd(g, n) && rd(A, m * n) && rd(lba, m) && rd(uba, m) &&
          rd(lbx, n) && rd(ubx, n))) return 2;
    double best = 1e300;
    for (int r = 0; r < 3; ++r) {
      struct timespec t0, t1;
      clock_gettime(CLOCK_MONOTONIC, &t0);
      ptctrl_qp_solve(n, m, H, g, A, lba, uba, lbx, ubx, x, la, lx, &it, work, iwork);
      clock_gettime(CLOCK_MONOTONIC, &t1);
      double us = 1e6 * (t1.tv_sec - t0.tv_sec) + 1e-3 * (t1.tv_nsec - t0.tv_nsec);
      if (us < best) best = us;
    }
    printf("%d %.3f\n", it, best);
  }
  return 0;
}
"""


def _qp_line(f: object, X0: np.ndarray, P: np.ndarray, w0: np.ndarray) -> str:
    """The step's QP (the function's first 7 outputs) as one line of _QP_TIMER's input."""
    out = f(X0, P.T, w0)  # type: ignore[operator]
    H, g, A, lba, uba, lbx, ubx = (np.array(o) for o in out[:7])
    parts = [H.ravel(order="F"), g, A.ravel(order="F"), lba, uba, lbx, ubx]
    text = " ".join(" ".join(repr(float(v)) for v in np.ravel(p)) for p in parts)
    return f"{g.size} {A.shape[0]} {text}"


def measure(start: float = 30.0, duration: float = 140.0) -> Iterator[Figure]:
    from ptctrl.export.mpc_c import RtiStep, build_exported, export_mpc, write_qp_solver

    records, rh = _record(start, duration)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        exp = export_mpc(out / "mpc")
        exe = build_exported(exp.directory)
        steps = {v: RtiStep(rh.variant(v).tr) for v in {r[0] for r in records}}
        vm_steps = {v: RtiStep(rh.variant(v).tr, jit=False) for v in steps}
        lines, py, wall, cpu, h_wall, h_cpu, dw, its = [], [], [], [], [], [], [], []
        vm_wall, qp_lines = [], []
        for i, (v, w0, p, lam) in enumerate(records):
            var = rh.variant(v)
            tr = var.tr
            P = np.asarray(tr.stage_parameters(p), float)
            lam0 = np.zeros(tr.N * tr.nh)
            inputs = np.concatenate([p[: tr.nX], P.ravel(), w0, lam0])
            lines.append(
                ("1 " if v == "locked" else "0 ") + " ".join(repr(float(x)) for x in inputs)
            )
            t0, c0 = time.perf_counter(), time.process_time()
            o = steps[v].step(p[: tr.nX], P, w0)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            its.append(steps[v].last.iterations)  # type: ignore[union-attr]
            py.append(np.concatenate(o))
            qp_lines.append(_qp_line(steps[v].function, p[: tr.nX], P, w0))
            if i % 10 == 0:
                t0 = time.perf_counter()
                vm_steps[v].step(p[: tr.nX], P, w0)
                vm_wall.append(time.perf_counter() - t0)
            t0, c0 = time.perf_counter(), time.process_time()
            ref = var.solver.solve(w0, p, lam)
            h_wall.append(time.perf_counter() - t0)
            h_cpu.append(time.process_time() - c0)
            dw.append(float(np.max(np.abs(ref.w - o[1]))))
        (out / "in.txt").write_text("\n".join(lines) + "\n")
        proc = subprocess.run(
            ["bash", "-c", f"time -p {exe} {out / 'in.txt'} 3 > {out / 'out.txt'}"],
            capture_output=True,
            text=True,
        )
        c_out = (out / "out.txt").read_text().splitlines()
        qp_dir = out / "qp"
        qp_dir.mkdir()
        write_qp_solver(qp_dir)
        (qp_dir / "main.c").write_text(_QP_TIMER)
        subprocess.run(
            ["cc", "-O2", "main.c", "ptctrl_qp.c", "-lm", "-o", "qp"], cwd=qp_dir, check=True
        )
        qp_proc = subprocess.run(
            [str(qp_dir / "qp")],
            input="\n".join(qp_lines) + "\n",
            capture_output=True,
            text=True,
            check=True,
        )
        qp_us = np.array([float(ln.split()[1]) for ln in qp_proc.stdout.splitlines()])
    err = proc.stderr.splitlines()
    figures = dict(ln.split()[:2] for ln in err if ln.startswith(("step_", "static", "user ")))
    failed = sum("returned" in ln for ln in err)
    worst = 0.0
    for ln, ref_out in zip(c_out, py, strict=True):
        c = np.array(ln.split(), float)
        worst = max(worst, float(np.max(np.abs(c - ref_out) / np.maximum(np.abs(ref_out), 1e-6))))
    c50 = float(figures["step_time_p50_us"]) / 1e3
    c99 = float(figures["step_time_p99_us"]) / 1e3
    # the harness runs every step 3 times (best-of timing): CPU per step = user / (3 n)
    c_cpu = float(figures["user"]) / (3 * len(records)) * 1e3
    p50, p99 = (float(np.percentile(wall, q)) * 1e3 for q in (50, 99))
    h50, h99 = (float(np.percentile(h_wall, q)) * 1e3 for q in (50, 99))
    yield Figure("records", len(records), "steps")
    yield Figure("c_steps_failed", failed, "steps")
    yield Figure("c_step_p50_wall", c50, "ms")
    yield Figure("c_step_p99_wall", c99, "ms")
    yield Figure("c_step_mean_cpu", c_cpu, "ms")
    yield Figure("c_static_memory", int(figures["static_memory_bytes"]) / 1024, "KiB")
    yield Figure("python_step_p50_wall", p50, "ms")
    yield Figure("python_step_p99_wall", p99, "ms")
    yield Figure("python_step_p50_cpu", float(np.percentile(cpu, 50)) * 1e3, "ms")
    yield Figure("python_step_p99_cpu", float(np.percentile(cpu, 99)) * 1e3, "ms")
    yield Figure("python_vm_step_p50_wall", float(np.percentile(vm_wall, 50)) * 1e3, "ms")
    yield Figure("c_qp_alone_p50_wall", float(np.percentile(qp_us, 50)) / 1e3, "ms")
    yield Figure("c_qp_alone_p99_wall", float(np.percentile(qp_us, 99)) / 1e3, "ms")
    yield Figure("c_qp_alone_mean_wall", float(np.mean(qp_us)) / 1e3, "ms")
    yield Figure("rti_hpipm_step_p50_wall", h50, "ms")
    yield Figure("rti_hpipm_step_p99_wall", h99, "ms")
    yield Figure("rti_hpipm_step_p50_cpu", float(np.percentile(h_cpu, 50)) * 1e3, "ms")
    yield Figure("ratio_python_over_c_p50_wall", p50 / c50, "x")
    yield Figure("ratio_python_over_c_p99_wall", p99 / c99, "x")
    yield Figure(
        "ratio_python_vm_over_c_p50_wall", float(np.percentile(vm_wall, 50)) * 1e3 / c50, "x"
    )
    yield Figure("ratio_rti_hpipm_over_c_p50_wall", h50 / c50, "x")
    yield Figure("c_vs_python_max_rel_diff", worst, "(abs floor 1e-6)")
    yield Figure("vs_rti_hpipm_max_abs_dw", max(dw), "(scaled iterate)")
    yield Figure("qp_iterations_max", max(its), "iterations")
    yield Figure("qp_iterations_mean", float(np.mean(its)), "iterations")


def run(quick: bool) -> Iterator[Figure]:
    yield from measure(30.0, 10.0 if quick else 140.0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--start", type=float, default=30.0)
    ap.add_argument("--duration", type=float, default=140.0)
    args = ap.parse_args()
    for fig in measure(args.start, args.duration):
        print(fig.line(), flush=True)


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
