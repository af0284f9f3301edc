"""The exported throttle-MPC step in C against the same step in Python (CasADi's VM) and
against the closed loop's default ``rti-hpipm``, on states recorded from a closed loop.

Records (variant, X0, P, warm start) of every solve of a throttle-MPC closed loop on UDDS
from ``--start`` for ``--duration`` s, exports and builds the C (``ptctrl export mpc``),
replays the records through the harness (cold multipliers: qrqp's robust start), and
prints: the C step's p50/p99 [ms] and static memory, the Python step's p50/p99 wall and
CPU (``time.process_time``) [ms], the ratio Python/C (labelled), the largest difference
C vs Python (relative, absolute floor 1e-6) and the largest difference of the new iterate
from ``rti-hpipm``'s.

Run ``python benchmarks/bench_mpc_c.py [--start 30 --duration 10]`` (about 3 min).
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    import ptctrl.evaluation.runner as runner
    from ptctrl.cycles import load_cycle
    from ptctrl.export.mpc_c import QrqpRtiStep, build_exported, export_mpc

    ap = argparse.ArgumentParser()
    ap.add_argument("--start", type=float, default=30.0)
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    records: list = []
    made: dict = {}
    make = runner.make_controller

    def recording(name, ctx):  # type: ignore[no-untyped-def]
        ctrl = make(name, ctx)
        ctrl.receding_horizon.observers.append(
            lambda v, w0, p, lam: records.append((v, w0.copy(), p.copy(), lam))
        )
        made["ctrl"] = ctrl
        return ctrl

    runner.make_controller = recording
    runner.run_closed_loop(
        "throttle-mpc", load_cycle("udds"), start=args.start, duration=args.duration
    )
    rh = made["ctrl"].receding_horizon
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        exp = export_mpc(out / "mpc")
        exe = build_exported(exp.directory)
        steps = {v: QrqpRtiStep(rh.variant(v).tr) for v in {r[0] for r in records}}
        lines, py, wall, cpu, dw = [], [], [], [], []
        for v, w0, p, lam in records:
            var = rh.variant(v)
            tr = var.tr
            lam0 = np.zeros(tr.N * tr.nh)
            lines.append(
                " ".join(
                    ["1" if v == "locked" else "0"]
                    + [repr(float(x)) for x in np.concatenate([p, w0, lam0])]
                )
            )
            t0, c0 = time.perf_counter(), time.process_time()
            o = steps[v].step(p[: tr.nX], tr.stage_parameters(p), w0, lam0)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            py.append(np.concatenate(o))
            ref = var.solver.solve(w0, p, lam)
            dw.append(float(np.max(np.abs(ref.w - o[1]))))
        (out / "in.txt").write_text("\n".join(lines) + "\n")
        proc = subprocess.run([str(exe), str(out / "in.txt")], capture_output=True, text=True)
    figures = dict(
        ln.split() for ln in proc.stderr.splitlines() if ln.startswith(("step_", "static"))
    )
    failed = sum("returned" in ln for ln in proc.stderr.splitlines())
    worst = 0.0
    for ln, ref in zip(proc.stdout.splitlines(), py, strict=True):
        c = np.array(ln.split(), float)
        worst = max(worst, float(np.max(np.abs(c - ref) / np.maximum(np.abs(ref), 1e-6))))
    c50, c99 = float(figures["step_time_p50_us"]) / 1e3, float(figures["step_time_p99_us"]) / 1e3
    p50, p99 = (float(np.percentile(wall, q)) * 1e3 for q in (50, 99))
    print(f"records                     {len(records)} (C steps failed: {failed})")
    print(f"C step p50 / p99            {c50:.3f} / {c99:.3f} ms (best of 1)")
    print(f"C static memory             {int(figures['static_memory_bytes']) / 1024:.0f} KiB")
    print(f"Python step p50 / p99 wall  {p50:.3f} / {p99:.3f} ms")
    print(
        "Python step p50 / p99 CPU   "
        f"{np.percentile(cpu, 50) * 1e3:.3f} / {np.percentile(cpu, 99) * 1e3:.3f} ms"
    )
    print(f"ratio Python/C (p50, wall)  {p50 / c50:.2f}x")
    print(f"C vs Python, max rel diff   {worst:.3g} (abs floor 1e-6)")
    print(f"vs rti-hpipm, max |dw|      {max(dw):.3g} (scaled iterate)")


if __name__ == "__main__":
    main()
