"""Four-cylinder crank-angle engine at 3000 rpm WOT on a dynamometer: speed and accuracy.

Figures (simulated seconds per second, single-threaded):

``multicycle_rtf_wall`` / ``multicycle_rtf_cpu``
    the fast multi-cycle path (:class:`~ptctrl.plant.engine.cylinder.cycle_sim.CycleResolvedEngine`:
    four cylinders, closed cycles integrated separately, crank, manifolds, PMDC dyno with
    PID) without NO/CO kinetics, per wall second and per CPU second of this process (on a
    shared machine the wall clock also counts other processes' time slices);
``multicycle_emissions_rtf_wall`` / ``..._cpu``
    the same with the NO/CO kinetics of every cycle;
``*_max_error_imep`` / ``*_max_error_p_max`` / ``*_max_error_no``
    largest relative deviation of a cycle's gross IMEP, peak pressure and engine-out NO
    from a tight-tolerance run of the same scenario (CVODES everywhere, rtol 1e-8, four
    times the output samples); the issue asks for 0.5 %, 0.5 % and 2 %;
``multicycle_compile_time`` (cold, into an empty cache) and ``multicycle_load_time``
    (from the cache: what later runs pay);
``multicycle_component_rtf_wall``
    for comparison, the acausal :class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine`
    on the dyno in the generic hybrid simulator (events located by re-integration).

Run ``python benchmarks/run.py multicycle_engine [--quick]``.
"""

from __future__ import annotations

import math
import os
import tempfile
import time

import numpy as np
from run import Figure

from ptctrl.plant.engine.cylinder.burned_kinetics import kinetics_available
from ptctrl.plant.engine.cylinder.cycle_sim import CycleResolvedEngine
from ptctrl.plant.library.dynamometer import Dynamometer

W_REF = 3000 * math.pi / 30
SPARK = math.radians(26.3)  # MBT of the calibrated law at 3000 rpm


def _run(engine: CycleResolvedEngine, t_final: float) -> tuple[object, float, float]:
    engine.simulate(0.05, load=Dynamometer(w_ref=W_REF), spark_advance=SPARK)  # warm up
    c0, w0 = time.process_time(), time.perf_counter()
    res = engine.simulate(t_final, load=Dynamometer(w_ref=W_REF), spark_advance=SPARK)
    return res, time.perf_counter() - w0, time.process_time() - c0


def _errors(fast: object, ref: object) -> dict[str, float]:
    a, b = fast.cycle_table(), ref.cycle_table()  # type: ignore[attr-defined]
    n = min(len(a), len(b))
    a, b = a.iloc[:n], b.iloc[:n]
    out = {
        "imep": float(np.max(np.abs(a.imep_gross / b.imep_gross - 1))),
        "p_max": float(np.max(np.abs(a.p_max / b.p_max - 1))),
    }
    if np.isfinite(b.no_ppm).all():
        out["no"] = float(np.max(np.abs(a.no_ppm / b.no_ppm - 1)))
    return out


def _cold_compile_time(emissions: bool) -> float:
    """Seconds to build and compile everything into an empty cache."""
    old = os.environ.get("PTCTRL_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["PTCTRL_CACHE_DIR"] = tmp
        try:
            t0 = time.perf_counter()
            _ = CycleResolvedEngine(emissions=emissions).window
            return time.perf_counter() - t0
        finally:
            if old is None:
                os.environ.pop("PTCTRL_CACHE_DIR", None)
            else:
                os.environ["PTCTRL_CACHE_DIR"] = old


def _component_rtf(t_final: float) -> float:
    from ptctrl.examples.engine_dyno import engine_dyno

    ex = engine_dyno(t_final=t_final)
    ex.simulate(dt=1e-3)  # compile / load the mode combinations
    w0 = time.perf_counter()
    ex.simulate(dt=1e-3)
    return t_final / (time.perf_counter() - w0)


def run(quick: bool):
    t_final = 0.5 if quick else 2.0
    cases = [("multicycle", False)]
    if kinetics_available():
        cases.append(("multicycle_emissions", True))
    for name, emissions in cases:
        if not quick:
            yield Figure(f"{name}_compile_time", _cold_compile_time(emissions), "s (empty cache)")
        t0 = time.perf_counter()
        engine = CycleResolvedEngine(emissions=emissions)
        _ = engine.window
        yield Figure(f"{name}_load_time", time.perf_counter() - t0, "s (from the cache)")
        res, wall, cpu = _run(engine, t_final)
        sim = float(res.t[-1] - res.t[0])  # type: ignore[attr-defined]
        yield Figure(f"{name}_rtf_wall", sim / wall, "simulated s per wall s")
        yield Figure(f"{name}_rtf_cpu", sim / cpu, "simulated s per CPU s (single thread)")
        reference = CycleResolvedEngine(
            emissions=emissions,
            rtol=1e-8,
            points=(144, 480, 180),
            single_zone="cvodes",
            kinetics_method="cvodes",
        )
        ref, _, _ = _run(reference, t_final)
        for key, value in _errors(res, ref).items():
            yield Figure(f"{name}_max_error_{key}", 100 * value, "% vs tight-tolerance run")
        late = res.t > 0.3 * res.t[-1]  # type: ignore[attr-defined]
        w = res["w"][late]  # type: ignore[index]
        yield Figure(f"{name}_mean_speed_error", (np.mean(w) - W_REF) * 30 / math.pi, "rpm")
    yield Figure(
        "multicycle_component_rtf_wall", _component_rtf(0.1 if quick else 0.3), "simulated s/s"
    )


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv[1:]):
        print(fig.line(), flush=True)
