"""Key figures of a drive-cycle run: fuel, tracking, shifts, jerk, energy."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ptctrl.cycles import DriveCycle
from ptctrl.sim.closed_loop import ClosedLoopResult
from ptctrl.units import m_s_to_kmh

__all__ = ["FUEL_DENSITY", "FUEL_RATE", "CycleKpis", "cycle_kpis", "total_variation_per_s"]

#: Gasoline density [kg/L] for volumetric consumption.
FUEL_DENSITY = 0.745

#: The engine's fuel mass flow [kg/s]; the fuel KPI is its exact integral when the run
#: integrated it (:func:`~ptctrl.powertrain.solver_defaults` asks for it).
FUEL_RATE = "engine.fuel_rate"


@dataclass(frozen=True)
class CycleKpis:
    """KPIs of one run (units in the names)."""

    cycle: str
    distance_km: float
    fuel_g: float
    fuel_l_per_100km: float
    speed_rms_error_kmh: float
    speed_max_error_kmh: float
    within_2kmh_fraction: float
    shifts: int
    jerk_rms_m_s3: float
    energy_balance_residual: float
    wall_time_s: float
    real_time_factor: float
    #: Total variation of the throttle and brake commands per second of cycle,
    #: Σ|u[k+1] − u[k]| / duration [1/s] (:func:`total_variation_per_s`): it grows when
    #: an input chatters or spikes, at equal tracking.
    throttle_tv_per_s: float
    brake_tv_per_s: float

    def to_dict(self) -> dict[str, float | int | str]:
        return asdict(self)


def _integral(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def total_variation_per_s(t: np.ndarray, u: np.ndarray) -> float:
    """Total variation of the sampled input ``u(t)`` per second, Σ|Δu| / (t_end − t_0) [1/s].

    A held (zero-order) command is varied only at its samples, so the sum over the samples
    is its total variation; 0 for a run shorter than one sample.
    """
    t, u = np.asarray(t, float), np.asarray(u, float)
    span = float(t[-1] - t[0]) if t.size else 0.0
    return float(np.sum(np.abs(np.diff(u))) / span) if span > 0 else 0.0


def cycle_kpis(run: ClosedLoopResult, cycle: DriveCycle) -> CycleKpis:
    """KPIs of ``run`` against ``cycle`` (signal names of the standard powertrain)."""
    res = run.result
    t = res.t
    v = res["vehicle.v"]
    error_kmh = m_s_to_kmh(np.asarray(cycle.speed_at(t)) - v)
    distance = float(res["vehicle.s"][-1] - res["vehicle.s"][0])
    if FUEL_RATE in res.signal_integrals:
        fuel_kg = float(res.integral(FUEL_RATE)[-1] - res.integral(FUEL_RATE)[0])
    else:  # from the samples: fine for a mean-value engine, aliased for a pulsating one
        fuel_kg = _integral(t, res[FUEL_RATE])
    accel = res["vehicle.a"]
    keep = np.diff(t) > 1e-9
    jerk = np.diff(accel)[keep] / np.diff(t)[keep]
    shifts = sum(1 for e in res.events if e.path == "gearbox.gear")
    litres = fuel_kg / FUEL_DENSITY
    return CycleKpis(
        cycle=cycle.name,
        distance_km=distance / 1e3,
        fuel_g=fuel_kg * 1e3,
        fuel_l_per_100km=litres / (distance / 1e5) if distance > 1.0 else float("nan"),
        speed_rms_error_kmh=float(np.sqrt(np.mean(error_kmh**2))),
        speed_max_error_kmh=float(np.max(np.abs(error_kmh))),
        within_2kmh_fraction=float(np.mean(np.abs(error_kmh) <= 2.0)),
        shifts=shifts,
        jerk_rms_m_s3=float(np.sqrt(np.mean(jerk**2))) if jerk.size else 0.0,
        energy_balance_residual=res.energy_balance().residual,
        wall_time_s=res.wall_time_s,
        real_time_factor=res.real_time_factor,
        throttle_tv_per_s=total_variation_per_s(t, res["engine.throttle"]),
        brake_tv_per_s=total_variation_per_s(t, res["brake.command"]),
    )
