"""Converter damping report (thesis §3.3): wall time of the full report.

:func:`ptctrl.analysis.converter_damping.converter_damping` (trims, exact linearization,
transfer functions, 1 % steps and the sine sweep on the hybrid nonlinear converter at 8
frequencies from 0.5 to 100 Hz in each of the three regimes) followed by
:func:`ptctrl.reports.damping_report.write_damping_report` (9 embedded figures and the
JSON). Target: under 5 s. Figures: the analysis, the report writing and their sum, the
sweep simulation's share, and the worst validation numbers (so a speed-up that breaks the
check shows).

Run ``python benchmarks/run.py damping_report`` (or this file directly).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from run import Figure

from ptctrl.analysis.converter_damping import converter_damping
from ptctrl.reports.damping_report import write_damping_report


def run(quick: bool):
    ts = time.perf_counter()
    converter_damping(validate=False)  # warm-up: plant assembly and CasADi plugin loading
    t0 = time.perf_counter()
    analysis = converter_damping(quick=quick)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        write_damping_report(analysis, Path(tmp))
    t2 = time.perf_counter()
    n_sweep = sum(len(m.sweep) for m in analysis.modes.values())
    tag = "quick" if quick else "full"
    yield Figure(f"damping_{tag}_analysis_time", t1 - t0, "s")
    yield Figure(f"damping_{tag}_report_write_time", t2 - t1, "s")
    yield Figure(f"damping_{tag}_total_time", t2 - t0, "s (target < 5)")
    yield Figure(f"damping_{tag}_total_time_with_setup", t2 - ts, "s")
    yield Figure(f"damping_{tag}_sweep_runs", n_sweep, "simulations")
    yield Figure(f"damping_{tag}_max_step_error", 100 * analysis.max_step_error(), "%")
    yield Figure(f"damping_{tag}_max_sweep_difference", analysis.max_sweep_difference_db(), "dB")


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv):
        print(fig.line())
