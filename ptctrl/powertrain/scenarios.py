"""Open-loop pedal scenarios of the powertrain from a standstill (thesis §3.4, Chapter 5)."""

from __future__ import annotations

from collections.abc import Mapping

from ptctrl.controllers import PedalProfile
from ptctrl.plant import Plant
from ptctrl.powertrain.builder import build_powertrain, default_parameters, solver_defaults
from ptctrl.powertrain.standstill import standstill_state
from ptctrl.sim import ClosedLoopResult, SolverOptions, simulate_closed_loop

__all__ = ["ramp", "run_profile"]


def ramp(t0: float, t1: float, v0: float, v1: float):
    """Piecewise-linear ``v0 → v1`` between ``t0`` and ``t1`` [s], held outside."""

    def value(t: float) -> float:
        if t <= t0:
            return v0
        if t >= t1:
            return v1
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)

    return value


def run_profile(
    profile: PedalProfile,
    t_final: float,
    *,
    params: Mapping[str, float] | None = None,
    engine: str = "mvem",
    plant: Plant | None = None,
    grade: float = 0.0,
    dt: float = 0.05,
    options: SolverOptions | None = None,
    record_dt: float | None = None,
) -> ClosedLoopResult:
    """Run ``profile`` from a standstill (engine idling, first gear) on a road of ``grade``
    [rad] for ``t_final`` seconds.

    ``dt`` is the controller period [s], ``record_dt`` an optional finer output interval
    [s]; the integrator settings default to rtol 1e-7 (mean-value engine) or
    :func:`~ptctrl.powertrain.solver_defaults` (crank-angle engine).
    """
    values = default_parameters(engine, params)
    plant = plant or build_powertrain(engine)
    x0, modes = standstill_state(plant, values, grade=grade)
    return simulate_closed_loop(
        plant,
        profile,
        t_final,
        params=values,
        dt=dt,
        inputs={"vehicle.grade": grade, "vehicle.wind": 0.0},
        x0=x0,
        modes=modes,
        options=options or _default_options(engine),
        record_dt=record_dt,
    )


def _default_options(engine: str) -> SolverOptions:
    if engine == "mvem":
        return SolverOptions(rtol=1e-7, atol=1e-9)
    return solver_defaults(engine)
