"""The shift MPC's fuel saving against the production baseline, at equal constraints.

Issue 15's comparison on the mean-value plant: every controller keeps the one drivability
constraint set (the KPIs count its violations), and a saving counts at equal tracking
(speed RMS error within the baseline's + 0.1 km/h, distance within 0.2 %) with no more
shifts. Per standard cycle (full length) the figures are, for ``production``, ``thesis``,
``shift-mpc``, ``dp`` and ``dp-mpc``:

- fuel [g], speed RMS error [km/h], distance [km], shifts, jerk RMS [m/s³] and the
  violations of the constraint set;
- ``<cycle>_<controller>_fuel_vs_production``: (fuel − production's) / production's [%];
- ``<cycle>_<controller>_equal_tracking``: 1 when the tracking and shift conditions
  above hold against production, else 0 (a saving without it is not one);
- ``<cycle>_dp_mpc_vs_dp``: (DP-MPC fuel − DP fuel) / DP fuel [%] (the DP's gears
  replayed with the MPC's pedals against the DP with the baseline driver's pedals);
- ``<cycle>_shift_mpc_vs_dp_mpc``: (shift-MPC fuel − DP-MPC fuel) / DP-MPC fuel [%]: the
  online gear planner against the offline DP optimum's gears, both with the same throttle
  MPC on the pedals (the like-for-like gap of the planner to the optimum).

The full run is ~25 min of CPU on the 2-core machine (the MPCs take 2–4 min per cycle);
``--quick`` runs UDDS 0–300 s only. Run
``python benchmarks/run.py fair_savings [--quick]`` or this file directly.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator

from run import Figure

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.kpi import MpcKpis
from ptctrl.evaluation.runner import run_closed_loop

CYCLES = ("udds", "wltc", "hwfet", "nedc")
CONTROLLERS = ("production", "thesis", "shift-mpc", "dp", "dp-mpc")

#: Equal tracking: speed RMS error at most the baseline's plus this [km/h] ...
RMS_MARGIN_KMH = 0.1
#: ... and the distance within this fraction of the baseline's [1].
DISTANCE_TOLERANCE = 0.002


def equal_tracking(k: MpcKpis, base: MpcKpis) -> bool:
    """Whether ``k`` tracks as well as ``base`` (issue 15's conditions) with no more shifts."""
    return (
        k.speed_rms_error_kmh <= base.speed_rms_error_kmh + RMS_MARGIN_KMH
        and abs(k.distance_km - base.distance_km) <= DISTANCE_TOLERANCE * base.distance_km
        and k.shifts <= base.shifts
    )


def run(quick: bool) -> Iterator[Figure]:
    for name in ("udds",) if quick else CYCLES:
        cycle = load_cycle(name)
        if quick:
            cycle = cycle.segment(0.0, 300.0)
        kpis = {c: run_closed_loop(c, cycle).kpis for c in CONTROLLERS}
        base = kpis["production"]
        for c, k in kpis.items():
            tag = f"{name}_{c.replace('-', '_')}"
            yield Figure(f"{tag}_fuel", k.fuel_g, "g")
            yield Figure(f"{tag}_speed_rms_error", k.speed_rms_error_kmh, "km/h")
            yield Figure(f"{tag}_distance", k.distance_km, "km")
            yield Figure(f"{tag}_shifts", k.shifts, "shifts")
            yield Figure(f"{tag}_jerk_rms", k.jerk_rms_m_s3, "m/s^3")
            yield Figure(f"{tag}_violations", k.drivability_violations_total, "")
            if c != "production":
                saving = 100.0 * (k.fuel_g - base.fuel_g) / base.fuel_g
                yield Figure(f"{tag}_fuel_vs_production", saving, "% (fuel vs production)")
                yield Figure(
                    f"{tag}_equal_tracking",
                    int(equal_tracking(k, base)),
                    "(1: RMS <= production's + 0.1 km/h, distance within 0.2 %, no more shifts)",
                )
        dp, dp_mpc = kpis["dp"].fuel_g, kpis["dp-mpc"].fuel_g
        yield Figure(f"{name}_dp_mpc_vs_dp", 100.0 * (dp_mpc - dp) / dp, "% (DP-MPC vs DP)")
        online = kpis["shift-mpc"].fuel_g
        yield Figure(
            f"{name}_shift_mpc_vs_dp_mpc",
            100.0 * (online - dp_mpc) / dp_mpc,
            "% (shift-MPC vs DP-MPC: online planner vs DP gears, same throttle MPC)",
        )


if __name__ == "__main__":
    for figure in run("--quick" in sys.argv[1:]):
        print(figure.line(), flush=True)
