"""Thesis and production baselines and the MPCs on UDDS 0-300 s: fuel, tracking and
drivability violations (issue 15's foundation: the constraint set and the baselines).

Figures per controller: fuel [g], speed RMS error [km/h], shifts, and the violations of
the shipped drivability constraint set by kind
(:func:`ptctrl.controllers.drivability.check_drivability`, via the closed-loop KPIs) and
their total. ``--quick`` runs the two baselines only (the MPCs take minutes).

Standalone: ``python benchmarks/bench_drivability.py [--quick] [controller ...]``.
"""

from __future__ import annotations

import sys

from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop

SEGMENT = (0.0, 300.0)
CONTROLLERS = ("thesis", "production", "throttle-mpc", "shift-mpc")
QUICK = ("thesis", "production")


def run(quick: bool, controllers: tuple[str, ...] | None = None):
    cycle = load_cycle("udds").segment(*SEGMENT)
    for name in controllers or (QUICK if quick else CONTROLLERS):
        k = run_closed_loop(name, cycle).kpis
        yield Figure(f"{name}_fuel", k.fuel_g, "g")
        yield Figure(f"{name}_speed_rms_error", k.speed_rms_error_kmh, "km/h")
        yield Figure(f"{name}_shifts", k.shifts, "shifts")
        for kind, count in k.drivability_violations.items():
            yield Figure(f"{name}_violations_{kind}", count, "")
        yield Figure(f"{name}_violations_total", k.drivability_violations_total, "")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--quick"]
    for figure in run("--quick" in sys.argv[1:], tuple(args) or None):
        print(figure.line(), flush=True)
