"""The powertrain with the crank-angle engine on a drive-cycle segment (issue 7: ≥ 5×).

Baseline driver and shift schedule on UDDS 15–75 s (idle, the first launch and the
cruise around 50 km/h; ``--quick``: 15–30 s). Figures:

``multicycle_first_run``
    wall seconds of the first run in this process (plant assembly of every visited mode
    combination; JIT compilation when the disk cache is cold);
``multicycle_real_time_factor``
    simulated seconds per wall second of a second, warm run in the same process — the
    figure the issue asks ≥ 5× of;
``mvem_real_time_factor`` and ``multicycle_vs_mvem``
    the mean-value powertrain on the same segment (JIT, warm) and the ratio;
``multicycle_events_per_s``
    guard events per simulated second (the crank-angle engine's strokes, 12 per cycle);
``multicycle_speed_rms_error``
    tracking of the segment [km/h] (the mean-value run's is printed alongside).

Run ``python benchmarks/run.py multicycle_powertrain [--quick]``.
"""

from __future__ import annotations

import time
from dataclasses import replace

from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.powertrain import build_powertrain, run_cycle, solver_defaults


def run(quick: bool):
    cycle = load_cycle("udds").segment(15.0, 15.0 if quick else 60.0)
    plant = build_powertrain("multicycle")
    t0 = time.perf_counter()
    run_cycle(cycle, engine="multicycle", plant=plant)
    yield Figure("multicycle_first_run", time.perf_counter() - t0, "s")
    warm = run_cycle(cycle, engine="multicycle", plant=plant)
    k = warm.kpis
    yield Figure("multicycle_real_time_factor", k.real_time_factor, "x (warm, target >= 5)")
    events = len(warm.run.result.events)
    yield Figure("multicycle_events_per_s", events / cycle.duration, "1/s")
    yield Figure("multicycle_speed_rms_error", k.speed_rms_error_kmh, "km/h")
    mvem_plant = build_powertrain("mvem")
    jit = replace(solver_defaults("mvem"), jit=True)
    run_cycle(cycle, plant=mvem_plant, options=jit)
    mvem = run_cycle(cycle, plant=mvem_plant, options=jit).kpis
    yield Figure("mvem_real_time_factor", mvem.real_time_factor, "x (warm)")
    yield Figure("mvem_speed_rms_error", mvem.speed_rms_error_kmh, "km/h")
    yield Figure("multicycle_vs_mvem", k.real_time_factor / mvem.real_time_factor, "x")
