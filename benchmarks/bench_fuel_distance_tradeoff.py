"""How much of a fuel-weighted MPC's saving is driving less: fuel against distance kept.

The shift MPC's saving against ``production`` grows with its fuel weight, but so does the
distance it falls short of the trace: a car that lags in every acceleration and never makes
it up uses less fuel for a shorter trip. The position feedback on the reference
(:class:`~ptctrl.mpc.distance_tracking.DistanceTracking`, option
``distance_time_constant_s``) makes the MPC give the distance back; what is left of the
saving then is the control's, not the trip's.

Per fuel weight (the default 8, then 16 and 24) with the feedback off and on (τ = 10 s), on
the full UDDS with the mean-value plant, the figures are the fuel against production's
[%], the distance against production's [%] and the speed RMS error [km/h]; a run counts as
equal tracking when the distance is within 0.2 % and the RMS within production's + 0.1 km/h
(:func:`bench_fair_savings.equal_tracking`).

Measured 2026-12-20 in one run (fuel vs production / distance vs production): the default
(weight 8, no feedback) −1.49 % / +0.09 %, with the feedback −1.40 % / +0.11 %; weight 16
without it −2.12 % / −0.44 % (not equal tracking), with it −1.52 % / +0.11 %; weight 24
without it −2.83 % / −1.20 % (not equal tracking), with it −1.45 % / +0.10 %. At equal
distance the saving stays at about 1.5 % whatever the weight.

~15 min of CPU (``--quick``: UDDS 0–300 s). Run
``python benchmarks/run.py fuel_distance_tradeoff [--quick]`` or this file.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator

from bench_fair_savings import equal_tracking
from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop

#: Fuel weights of the shift MPC's throttle problem tried (8 is the default).
FUEL_WEIGHTS = (8.0, 16.0, 24.0)
#: Time constant of the distance feedback when on [s].
TIME_CONSTANT_S = 10.0


def run(quick: bool = False) -> Iterator[Figure]:
    cycle = load_cycle("udds")
    if quick:  # the first two hills only: a smoke run, not the figure
        cycle = cycle.segment(0.0, 300.0)
    base = run_closed_loop("production", cycle).kpis
    yield Figure("udds_production_fuel", base.fuel_g, "g")
    for weight in FUEL_WEIGHTS:
        for tau in (0.0, TIME_CONSTANT_S):
            options = {"weights": {"fuel": weight}, "distance_time_constant_s": tau}
            k = run_closed_loop("shift-mpc", cycle, options=options).kpis
            tag = f"udds_fuel_weight_{weight:g}_distance_tau_{tau:g}"
            fuel = 100.0 * (k.fuel_g - base.fuel_g) / base.fuel_g
            distance = 100.0 * (k.distance_km - base.distance_km) / base.distance_km
            yield Figure(f"{tag}_fuel_vs_production", fuel, "% (fuel vs production)")
            yield Figure(f"{tag}_distance_vs_production", distance, "% (distance vs production)")
            yield Figure(f"{tag}_speed_rms_error", k.speed_rms_error_kmh, "km/h")
            yield Figure(
                f"{tag}_equal_tracking",
                int(equal_tracking(k, base)),
                "(1: RMS <= production's + 0.1 km/h, distance within 0.2 %, no more shifts)",
            )


if __name__ == "__main__":
    for figure in run("--quick" in sys.argv[1:]):
        print(figure.line(), flush=True)
