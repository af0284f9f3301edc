"""Thesis and production baselines and the MPCs: fuel, tracking and drivability
violations (issue 15: one constraint set, two baselines).

Figures per controller and case: fuel [g], speed RMS error [km/h], shifts, the
violations of the shipped drivability constraint set by kind
(:func:`ptctrl.controllers.drivability.check_drivability`, via the closed-loop KPIs) and
their total, the infeasible time [s] and the step CPU time p99 [ms].

Modes:

- default: UDDS 0-300 s, the baselines and the MPCs (the MPCs take minutes);
- ``--quick``: UDDS 0-300 s, the two baselines;
- ``--full``: the two baselines on the full UDDS, WLTC, HWFET and NEDC, on grades of
  ±4 and ±8 % (UDDS and HWFET) and with the vehicle mass −20 %/+20 % known to the
  controller (UDDS and WLTC): 32 runs, about 15 min on one core.

Standalone: ``python benchmarks/bench_drivability.py [--quick | --full] [controller ...]``.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator

from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import grade_rad, run_closed_loop

SEGMENT = (0.0, 300.0)
CONTROLLERS = ("thesis", "production", "throttle-mpc", "shift-mpc")
QUICK = ("thesis", "production")

#: Vehicle mass of the shipped sedan [kg] (``vehicle.m`` of sedan_driveline).
MASS_KG = 1417.0

#: (cycle, grade [%], mass factor) of the full mode.
FULL_CASES: tuple[tuple[str, float, float], ...] = (
    *((c, 0.0, 1.0) for c in ("udds", "wltc", "hwfet", "nedc")),
    *((c, g, 1.0) for c in ("udds", "hwfet") for g in (-8.0, -4.0, 4.0, 8.0)),
    *((c, 0.0, f) for c in ("udds", "wltc") for f in (0.8, 1.2)),
)


def _figures(prefix: str, k) -> Iterator[Figure]:
    yield Figure(f"{prefix}_fuel", k.fuel_g, "g")
    yield Figure(f"{prefix}_speed_rms_error", k.speed_rms_error_kmh, "km/h")
    yield Figure(f"{prefix}_shifts", k.shifts, "shifts")
    for kind, count in k.drivability_violations.items():
        if count:
            yield Figure(f"{prefix}_violations_{kind}", count, "")
    yield Figure(f"{prefix}_violations_total", k.drivability_violations_total, "")
    yield Figure(f"{prefix}_infeasible_time", k.infeasible_time_s, "s")
    yield Figure(f"{prefix}_step_cpu_p99", k.step_cpu_ms.get("p99", float("nan")), "ms")


def run(quick: bool, controllers: tuple[str, ...] | None = None, full: bool = False):
    if full:
        for cycle_name, grade, factor in FULL_CASES:
            cycle = load_cycle(cycle_name)
            params = {"vehicle.m": MASS_KG * factor} if factor != 1.0 else None
            case = f"{cycle_name}_grade{grade:+g}_mass{factor:g}"
            for name in controllers or QUICK:
                k = run_closed_loop(name, cycle, grade=grade_rad(grade), params=params).kpis
                yield from _figures(f"{name}_{case}", k)
        return
    cycle = load_cycle("udds").segment(*SEGMENT)
    for name in controllers or (QUICK if quick else CONTROLLERS):
        yield from _figures(name, run_closed_loop(name, cycle).kpis)


if __name__ == "__main__":
    flags = {"--quick", "--full"}
    args = [a for a in sys.argv[1:] if a not in flags]
    figures = run("--quick" in sys.argv[1:], tuple(args) or None, full="--full" in sys.argv[1:])
    for figure in figures:
        print(figure.line(), flush=True)
