"""MVEM powertrain on the four standard cycles with the rule-based driver.

Prints per cycle the real-time factor and the KPIs of issue 5 (tracking, fuel, energy).
Integrators are JIT-compiled and cached on disk (``ptctrl.cache``); the first run
of a cycle may pay compilation, reported separately as ``compile_time``; the real-time
factor is that of a second, warm run in the same process. Baseline for the ratio: the
same run without JIT.
"""

from __future__ import annotations

import time

from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.powertrain import build_powertrain, run_cycle
from ptctrl.sim import SolverOptions

JIT = SolverOptions(rtol=1e-6, atol=1e-8, jit=True)
PLAIN = SolverOptions(rtol=1e-6, atol=1e-8)


def run(quick: bool):
    plant = build_powertrain()
    names = ("wltc",) if quick else ("udds", "hwfet", "wltc", "nedc")
    for name in names:
        cycle = load_cycle(name)
        if quick:
            cycle = cycle.segment(0.0, 300.0)
        t0 = time.perf_counter()
        run_cycle(cycle, plant=plant, options=JIT)
        first = time.perf_counter() - t0
        warm = run_cycle(cycle, plant=plant, options=JIT)
        k = warm.kpis
        yield Figure(f"{name}_compile_and_first_run", first, "s")
        yield Figure(f"{name}_real_time_factor", k.real_time_factor, "x")
        yield Figure(f"{name}_within_2kmh", 100 * k.within_2kmh_fraction, "% of time")
        yield Figure(f"{name}_speed_rms_error", k.speed_rms_error_kmh, "km/h")
        yield Figure(f"{name}_fuel", k.fuel_l_per_100km, "L/100 km")
        yield Figure(f"{name}_shifts", k.shifts, "shifts")
        yield Figure(f"{name}_energy_balance_residual", abs(k.energy_balance_residual), "relative")
        if name == "wltc":
            plain = run_cycle(cycle, plant=plant, options=PLAIN).kpis
            yield Figure("wltc_real_time_factor_without_jit", plain.real_time_factor, "x")
            yield Figure("wltc_jit_speedup", k.real_time_factor / plain.real_time_factor, "x")
