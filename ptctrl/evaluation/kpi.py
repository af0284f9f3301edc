"""Closed-loop KPIs: the drive-cycle KPIs plus gears, solver timing and fallbacks."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ptctrl.controllers.drivability import DrivabilityConstraints, check_drivability
from ptctrl.cycles import DriveCycle
from ptctrl.powertrain.kpi import CycleKpis, cycle_kpis
from ptctrl.sim.closed_loop import ClosedLoopResult

__all__ = ["MpcKpis", "closed_loop_kpis", "percentiles_ms"]


def percentiles_ms(seconds: np.ndarray) -> dict[str, float]:
    """``{"p50", "p95", "p99", "max"}`` of durations given in seconds, in milliseconds."""
    s = np.asarray(seconds, float) * 1e3
    if s.size == 0:
        return {"p50": float("nan"), "p95": float("nan"), "p99": float("nan"), "max": float("nan")}
    return {
        "p50": float(np.percentile(s, 50)),
        "p95": float(np.percentile(s, 95)),
        "p99": float(np.percentile(s, 99)),
        "max": float(np.max(s)),
    }


@dataclass(frozen=True)
class MpcKpis(CycleKpis):
    """:class:`~ptctrl.powertrain.kpi.CycleKpis` plus what a closed-loop study compares.

    Attributes
    ----------
    controller, plant
        Names of the controller and the plant.
    time_in_gear_s
        Seconds spent in each gear (``"1"`` … ``"4"``, ``"N"``).
    solve_ms
        Percentiles of the optimiser's solve time per sample [ms] (for a controller
        without an optimiser: of its ``step`` call).
    step_ms
        Percentiles of the whole ``controller.step`` call [ms].
    fallbacks
        Samples on a fallback (shifted previous plan or the baseline driver).
    fallbacks_by_kind
        The same by kind (``{"plan": n, "driver": m}``).
    drivability_violations
        Violations of the drivability constraint set by kind
        (:func:`~ptctrl.controllers.drivability.check_drivability`; every kind, zeros
        included).
    drivability_violations_total
        Their sum (0: the run kept every constraint).
    """

    controller: str = ""
    plant: str = ""
    time_in_gear_s: dict[str, float] = field(default_factory=dict)
    solve_ms: dict[str, float] = field(default_factory=dict)
    step_ms: dict[str, float] = field(default_factory=dict)
    fallbacks: int = 0
    fallbacks_by_kind: dict[str, int] = field(default_factory=dict)
    drivability_violations: dict[str, int] = field(default_factory=dict)
    drivability_violations_total: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> dict[str, Any]:
        """The JSON of ``ptctrl closed-loop`` (issue 8 item 7); non-finite numbers
        (e.g. L/100 km of a run that does not move) become ``None``."""
        return _finite(
            {
                "controller": self.controller,
                "plant": self.plant,
                "cycle": self.cycle,
                "distance_km": self.distance_km,
                "fuel_g": self.fuel_g,
                "fuel_l_per_100km": self.fuel_l_per_100km,
                "speed_rms_error_kmh": self.speed_rms_error_kmh,
                "speed_max_error_kmh": self.speed_max_error_kmh,
                "jerk_rms_m_s3": self.jerk_rms_m_s3,
                "throttle_tv_per_s": self.throttle_tv_per_s,
                "brake_tv_per_s": self.brake_tv_per_s,
                "shifts": self.shifts,
                "time_in_gear_s": dict(self.time_in_gear_s),
                "solve_ms": dict(self.solve_ms),
                "fallbacks": self.fallbacks,
                "real_time_factor": self.real_time_factor,
            }
        )


def _finite(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def closed_loop_kpis(
    run: ClosedLoopResult,
    cycle: DriveCycle,
    *,
    controller: str,
    plant: str,
    constraints: DrivabilityConstraints | None = None,
) -> MpcKpis:
    """KPIs of a closed-loop ``run`` against ``cycle``; the drivability violations are
    counted against ``constraints`` (default: the shipped constraint set)."""
    base = cycle_kpis(run, cycle)
    res = run.result
    gears = np.asarray(res.mode("gearbox.gear")).astype(str)
    dt = np.diff(res.t, append=res.t[-1])
    time_in_gear = {g: float(np.sum(dt[gears == g])) for g in sorted(set(gears))}
    solve = [a.info["solve_time_s"] for a in run.actions if "solve_time_s" in a.info]
    last = run.actions[-1].info.get("fallbacks", {}) if run.actions else {}
    by_kind = {k: int(v) for k, v in dict(last).items()}
    drivability = check_drivability(run, constraints)
    return MpcKpis(
        **asdict(base),
        controller=controller,
        plant=plant,
        time_in_gear_s=time_in_gear,
        solve_ms=percentiles_ms(np.array(solve) if solve else run.step_time_s),
        step_ms=percentiles_ms(run.step_time_s),
        fallbacks=int(sum(by_kind.values())),
        fallbacks_by_kind=by_kind,
        drivability_violations=dict(drivability.counts),
        drivability_violations_total=drivability.total,
    )
