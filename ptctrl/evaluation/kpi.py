"""Closed-loop KPIs: the drive-cycle KPIs plus gears, solver timing and fallbacks."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ptctrl.controllers.drivability import (
    DrivabilityConstraints,
    DrivabilityTrace,
    check_drivability,
)
from ptctrl.cycles import DriveCycle
from ptctrl.powertrain.kpi import CycleKpis, cycle_kpis
from ptctrl.sim.closed_loop import ClosedLoopResult
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

__all__ = [
    "INFEASIBLE_ERROR_KMH",
    "INFEASIBLE_THROTTLE",
    "OVERLAP_THRESHOLD",
    "MpcKpis",
    "closed_loop_kpis",
    "percentiles_ms",
]

#: Pedal [1] above which throttle and brake count as applied together (overlap).
OVERLAP_THRESHOLD = 0.02

#: Throttle [1] at or above which the car gives all it has (infeasible time).
INFEASIBLE_THROTTLE = 0.99

#: Shortfall [km/h] below the trace at full throttle that counts as infeasible time.
INFEASIBLE_ERROR_KMH = 1.0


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
    feedback
        What the controller read: ``"truth"`` (the plant's signals) or ``"sensors"``
        (readings of a sensor set, behind an estimator).
    time_in_gear_s
        Seconds spent in each gear (``"1"`` … ``"4"``, ``"N"``).
    solve_ms
        Percentiles of the optimiser's solve time per sample [ms] (for a controller
        without an optimiser: of its ``step`` call).
    step_ms
        Percentiles of the whole ``controller.step`` call [ms] (wall time).
    step_cpu_ms
        Percentiles of the process CPU time over the ``controller.step`` call [ms]
        (:func:`time.process_time`; a loaded machine does not make it grow).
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
    pedal_overlap_fraction
        Fraction of the samples with throttle and brake both above
        :data:`OVERLAP_THRESHOLD` [1].
    infeasible_time_s
        Time with the throttle at or above :data:`INFEASIBLE_THROTTLE` and the car more
        than :data:`INFEASIBLE_ERROR_KMH` below the trace [s]: the trace asks more than the
        car gives (the tracking error there is not the controller's).
    locked_engine_speed_min_rpm
        Least engine speed with the converter locked [rpm] (``nan``: never locked).
    locked_speed_margin_rpm
        Least margin of the locked engine speed above the gear's floor
        (:attr:`~ptctrl.controllers.drivability.DrivabilityConstraints.w_locked_min`) [rpm]
        (negative: lugging; ``nan``: never locked).
    """

    controller: str = ""
    plant: str = ""
    feedback: str = "truth"
    time_in_gear_s: dict[str, float] = field(default_factory=dict)
    solve_ms: dict[str, float] = field(default_factory=dict)
    step_ms: dict[str, float] = field(default_factory=dict)
    fallbacks: int = 0
    fallbacks_by_kind: dict[str, int] = field(default_factory=dict)
    drivability_violations: dict[str, int] = field(default_factory=dict)
    drivability_violations_total: int = 0
    step_cpu_ms: dict[str, float] = field(default_factory=dict)
    pedal_overlap_fraction: float = 0.0
    infeasible_time_s: float = 0.0
    locked_engine_speed_min_rpm: float = float("nan")
    locked_speed_margin_rpm: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> dict[str, Any]:
        """The JSON of ``ptctrl closed-loop`` (issue 8 item 7); non-finite numbers
        (e.g. L/100 km of a run that does not move) become ``None``."""
        return _finite(
            {
                "controller": self.controller,
                "plant": self.plant,
                "feedback": self.feedback,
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
                "step_ms": dict(self.step_ms),
                "step_cpu_ms": dict(self.step_cpu_ms),
                "fallbacks": self.fallbacks,
                "real_time_factor": self.real_time_factor,
                "drivability_violations": dict(self.drivability_violations),
                "drivability_violations_total": self.drivability_violations_total,
                "pedal_overlap_fraction": self.pedal_overlap_fraction,
                "infeasible_time_s": self.infeasible_time_s,
                "locked_engine_speed_min_rpm": self.locked_engine_speed_min_rpm,
                "locked_speed_margin_rpm": self.locked_speed_margin_rpm,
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
    c = constraints or DrivabilityConstraints.default()
    drivability = check_drivability(run, c)
    cpu = run.step_cpu_s
    actuation = _actuation_kpis(run, cycle, c)
    return MpcKpis(
        **asdict(base),
        controller=controller,
        plant=plant,
        feedback=run.feedback,
        time_in_gear_s=time_in_gear,
        solve_ms=percentiles_ms(np.array(solve) if solve else run.step_time_s),
        step_ms=percentiles_ms(run.step_time_s),
        fallbacks=int(sum(by_kind.values())),
        fallbacks_by_kind=by_kind,
        drivability_violations=dict(drivability.counts),
        drivability_violations_total=drivability.total,
        step_cpu_ms=percentiles_ms(cpu) if cpu.size else {},
        pedal_overlap_fraction=actuation["pedal_overlap_fraction"],
        infeasible_time_s=actuation["infeasible_time_s"],
        locked_engine_speed_min_rpm=actuation["locked_engine_speed_min_rpm"],
        locked_speed_margin_rpm=actuation["locked_speed_margin_rpm"],
    )


def _actuation_kpis(
    run: ClosedLoopResult, cycle: DriveCycle, constraints: DrivabilityConstraints
) -> dict[str, float]:
    """Pedal overlap, infeasible time and the locked-converter engine speed of ``run``."""
    res = run.result
    t = np.asarray(res.t, float)
    throttle = np.asarray(res["engine.throttle"], float)
    brake = np.asarray(res["brake.command"], float)
    overlap = (throttle > OVERLAP_THRESHOLD) & (brake > OVERLAP_THRESHOLD)
    # each sample holds its values until the next (zero-order, as the controller applied)
    dt = np.diff(t, append=t[-1])
    shortfall_kmh = m_s_to_kmh(np.asarray(cycle.speed_at(t)) - np.asarray(res["vehicle.v"]))
    infeasible = (throttle >= INFEASIBLE_THROTTLE) & (shortfall_kmh > INFEASIBLE_ERROR_KMH)
    trace = DrivabilityTrace.from_result(run)
    gear = np.array([int(g) if g.isdigit() else 0 for g in trace.gear])
    locked = (np.asarray(trace.lockup) == "locked") & (gear > 0)
    w = np.asarray(trace.engine_speed, float)
    if locked.any():
        floor = np.array([np.inf, *constraints.w_locked_min])[gear]
        w_min = float(rad_s_to_rpm(np.min(w[locked])))
        margin = float(rad_s_to_rpm(np.min(w[locked] - floor[locked])))
    else:
        w_min = margin = float("nan")
    return {
        "pedal_overlap_fraction": float(np.mean(overlap)) if t.size else 0.0,
        "infeasible_time_s": float(np.sum(dt[infeasible])),
        "locked_engine_speed_min_rpm": w_min,
        "locked_speed_margin_rpm": margin,
    }
