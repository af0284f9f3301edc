"""Mean-value powertrain over WLTC: warm real-time factor, accuracy, cold start (issue 16).

Four integrations of the same closed loop (baseline driver, 0.05 s samples) in one run:

* ``tight``: CVODES at rtol 1e-10 (the reference for the accuracy figures);
* ``bdf``: today's CVODES settings of :func:`~ptctrl.powertrain.solver_defaults`, every
  mode JIT-compiled on entry;
* ``cli``: the command line's settings (``solver_defaults(jit=True)``: CVODES, a mode
  compiled by the background compiler once it has taken ``JIT_AFTER_STEPS`` steps);
* ``ros2``: ``method="rosenbrock"`` (fixed-step ROS2, substeps <= 10 ms), each mode
  compiled (-O1, by a background compiler) once it has taken 50 steps.

Warm figures are the second run in the process (everything compiled and loaded), wall
and CPU. The cold starts run in a fresh process with an empty ``PTCTRL_CACHE_DIR``:
``cold_cli`` is the command itself, ``ptctrl simulate --cycle wltc`` (its wall time from
interpreter start to exit, the background compiles it finishes at exit included; CPU and
peak RSS of the process and of its compilers), ``cold_rosenbrock`` a ROS2 run from
Python. ``--quick``: the first 300 s of the cycle.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from run import Figure, cold_command

from ptctrl.cache import finish_background
from ptctrl.cycles import load_cycle
from ptctrl.powertrain import build_powertrain, run_cycle, solver_defaults
from ptctrl.powertrain.builder import JIT_AFTER_STEPS
from ptctrl.progress import set_quiet

ROOT = Path(__file__).resolve().parent.parent

#: today's settings with the CLI's JIT
BDF = replace(solver_defaults("mvem"), jit=True)
#: the fast path: ROS2, each mode compiled in the background once it has taken 50 steps
ROS2 = replace(
    solver_defaults("mvem"),
    method="rosenbrock",
    max_substep=1e-2,
    jit=True,
    jit_after_steps=50,
    jit_flags=("-O1",),
    jit_background=True,
)
TIGHT = replace(solver_defaults("mvem"), rtol=1e-10, atol=1e-12)
#: the command line's
CLI = solver_defaults("mvem", jit=True)

#: the child process of the cold start: one run, its KPIs as JSON on stdout
_COLD = """
import json, resource, sys, time
from dataclasses import replace
from ptctrl.cache import finish_background
from ptctrl.cycles import load_cycle
from ptctrl.powertrain import run_cycle, solver_defaults
from ptctrl.progress import set_quiet
set_quiet(True)
duration = float(sys.argv[1])
cycle = load_cycle("wltc").segment(0.0, duration)
options = replace(solver_defaults("mvem"), jit=True, method="rosenbrock", max_substep=1e-2,
                  jit_after_steps=50, jit_flags=("-O1",), jit_background=True)
k = run_cycle(cycle, options=options).kpis
who = (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
rss = [resource.getrusage(w).ru_maxrss / 1024 for w in who]
print(json.dumps({"fuel_g": k.fuel_g, "cpu_s": time.process_time(), "rss_mb": rss}))
"""


def _cold_rosenbrock(duration: float) -> tuple[float, float, list[float], dict]:
    """Wall [s], child CPU [s], peak RSS [MB] (of the process, of its largest compiler)
    and KPIs of a ROS2 run in a fresh process with an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PTCTRL_CACHE_DIR": cache, "PYTHONPATH": str(ROOT)}
        t0 = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", _COLD, str(duration)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        wall = time.perf_counter() - t0
        # after the child's exit: its background compiles have finished (at exit)
        entries = sum(1 for p in Path(cache).iterdir() if p.suffix in (".casadi", ".so"))
    info = json.loads(out.stdout.strip().splitlines()[-1])
    info["entries"] = entries
    return wall, info["cpu_s"], info["rss_mb"], info


def run(quick: bool):
    set_quiet(True)
    cycle = load_cycle("wltc")
    if quick:
        cycle = cycle.segment(0.0, 300.0)
    plant = build_powertrain()
    kpis = {}
    for name, options in (("tight", TIGHT), ("bdf", BDF), ("cli", CLI), ("ros2", ROS2)):
        if name != "tight":
            run_cycle(cycle, plant=plant, options=options)  # compile / load
            finish_background()
        w0, c0 = time.perf_counter(), time.process_time()
        k = run_cycle(cycle, plant=plant, options=options).kpis
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        kpis[name] = k
        yield Figure(f"{name}_real_time_factor_wall", cycle.duration / wall, "x")
        yield Figure(f"{name}_real_time_factor_cpu", cycle.duration / cpu, "x")
        yield Figure(f"{name}_fuel", k.fuel_g, "g")
        yield Figure(f"{name}_speed_rms_error", k.speed_rms_error_kmh, "km/h")
        yield Figure(f"{name}_energy_balance_residual", abs(k.energy_balance_residual), "relative")
        yield Figure(f"{name}_shifts", k.shifts, "shifts")
    ref = kpis["tight"]
    for name in ("bdf", "cli", "ros2"):
        k = kpis[name]
        yield Figure(f"{name}_fuel_vs_tight", 100 * (k.fuel_g / ref.fuel_g - 1), "%")
        yield Figure(
            f"{name}_speed_rms_vs_tight",
            100 * (k.speed_rms_error_kmh / ref.speed_rms_error_kmh - 1),
            "%",
        )
    argv = ["simulate", "--cycle", "wltc", "--json"]
    if quick:
        argv += ["--duration", f"{cycle.duration:g}"]
    cli = cold_command(argv, timeout_s=600.0)
    how = "" if cli.finished else f", DID NOT FINISH (exit {cli.returncode})"
    label = f"s (ptctrl simulate --cycle wltc, target <= 30{how})"
    yield Figure("cold_cli_wall", cli.wall_s, label)
    yield Figure("cold_cli_cpu", cli.cpu_s, "s (the process and its compilers)")
    yield Figure("cold_cli_peak_rss", cli.peak_rss_mb, "MB (largest process)")
    yield Figure("cold_cli_compiled_functions", cli.entries, f"functions ({JIT_AFTER_STEPS=})")
    wall, cpu, rss, info = _cold_rosenbrock(cycle.duration)
    yield Figure("cold_rosenbrock_wall", wall, "s")
    yield Figure("cold_rosenbrock_cpu_python", cpu, "s")
    yield Figure("cold_rosenbrock_peak_rss_python", rss[0], "MB")
    yield Figure("cold_rosenbrock_peak_rss_compiler", rss[1], "MB")
    yield Figure("cold_rosenbrock_compiled_functions", info["entries"], "functions")


if __name__ == "__main__":  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    for fig in run("--quick" in sys.argv):
        print(fig.line(), flush=True)
