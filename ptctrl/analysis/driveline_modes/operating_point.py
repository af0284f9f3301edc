"""Steady cruise operating points: mode combination, initial guesses, trim with the spark
at MBT, and the consistency check of the stator mode and the guards."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ptctrl.analysis.driveline_modes.constants import (
    ENGINE_TORQUE,
    GEARS,
    LOCKUP_CAPACITY,
    LOCKUP_STATES,
)
from ptctrl.analysis.driveline_modes.plant import parameter_values
from ptctrl.errors import OperatingPointError, PtctrlError
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem
from ptctrl.plant import Plant
from ptctrl.units import kmh_to_m_s

# held with the speed: they integrate it, so they are not steady at cruise
_HELD_STATES = ("vehicle.s", "vehicle.h")


def cruise_modes(gear: str, lockup: str, stator: str) -> dict[str, str]:
    """Mode combination of steady driving in ``gear`` with the lock-up clutch ``lockup``."""
    if gear not in GEARS:
        raise PtctrlError(f"gear must be one of {', '.join(GEARS)}, not '{gear}'")
    if lockup not in LOCKUP_STATES:
        raise PtctrlError(f"lock-up state must be one of {', '.join(LOCKUP_STATES)}")
    return {
        "gearbox.gear": gear,
        "gearbox.phase": "engaged",
        "gearbox.power_flow": "forward",
        "final_drive.power_flow": "forward",
        "brake.state": "slip_forward",
        "converter.stator": stator,
        "converter.lockup": lockup,
    }


def _guesses(
    v: Mapping[str, float], gear: str, lockup: str, stator: str, speed: float
) -> list[dict[str, float]]:
    """Initial guesses: kinematics from the speed, converter slip and flow scaled from the
    Table 3.1 converter at its coupling point (Q = 0.0346 m³/s at w_p = 223 rad/s)."""
    w_wheel = speed / v["tire.r"]
    w_out = w_wheel * v["final_drive.ratio"]
    w_t = w_out * v[f"gearbox.ratio_{gear}"]
    flow = v["converter.A"] * v["converter.r_p"] / (0.0097 * 0.11)
    out = []
    slips = (0.0,) if lockup == "locked" else (0.08, 0.04, 0.15, 0.3)
    for slip in slips:
        w_e = w_t / (1.0 - slip)
        q = 0.0 if lockup == "locked" else 0.0346 * flow * (w_e / 223.0) * min(1.0, 4 * slip)
        w_s = (w_e if lockup == "locked" else 0.6 * w_e) if stator == "free" else 0.0
        out.append(
            {
                "engine.w": w_e,
                "converter.w_p": w_e,
                "converter.w_t": w_t,
                "converter.w_s": w_s,
                "converter.Q": q,
                "output_shaft.w": w_out,
                "wheel.w": w_wheel,
                "drive_shaft.phi_rel": 0.0,
                "tire.delta": 0.0,
                "engine.p_m": 4.0e4,
                "engine.T_m": 293.0,
                "engine.x_egr": 0.0,
                "engine.p_exh": 1.02e5,
                "engine.idle_integral": 0.0,
                "engine.throttle": 0.08,
            }
        )
    return out


def _consistent(plant: Plant, op: OperatingPoint) -> str:
    """Why ``op`` would leave its modes at once ('' if it would not)."""
    stator = op.modes["converter.stator"]
    if stator == "locked" and op["converter.tau_s"] < 0.0:
        return f"locked stator with reaction τ_s = {op['converter.tau_s']:.3g} N·m < 0"
    if stator == "free" and op["converter.w_s"] < 0.0:
        return f"free stator turning backwards (w_s = {op['converter.w_s']:.3g} rad/s)"
    dae = plant.dae(op.modes)
    g = np.array(dae.guards(op.x_vector, op.z_vector, op.u_vector, op.p)).ravel()
    bad = [
        f"{comp}.{var} → {target} ({val:.3g})"
        for (comp, var, target), val in zip(dae.guard_info, g, strict=True)
        if val < 0.0 and not (comp == "converter" and var == "stator")
    ]
    return "guards violated: " + ", ".join(bad) if bad else ""


def cruise_operating_point(
    plant: Plant,
    params: Mapping[str, float],
    gear: str,
    lockup: str,
    speed_kmh: float,
    *,
    spark: float | str = "mbt",
    tol: float = 1e-6,
) -> OperatingPoint:
    """Steady cruise on a flat road in ``gear`` at ``speed_kmh`` with the lock-up ``lockup``.

    Parameters
    ----------
    plant
        :func:`driveline_plant` (any plant with its component names and the
        :data:`ENGINE_TORQUE` input).
    params
        Full parameter values by path (e.g. :func:`driveline_parameters`).
    gear
        ``"1"`` … ``"4"``.
    lockup
        ``"open"`` or ``"locked"``.
    speed_kmh
        Vehicle speed [km/h].
    spark
        Spark advance [rad], or ``"mbt"`` for the engine's MBT advance at the trimmed point
        (fixed-point iteration to 1e-6 rad).
    tol
        Largest steady-state residual (mixed units: rad/s², Pa/s, K/s, m/s²).

    Returns
    -------
    OperatingPoint
        Throttle solved; stator mode as the trim finds it (package docstring).

    Raises
    ------
    OperatingPointError
        If no stator mode gives a converged, consistent steady state.
    """
    if not (np.isfinite(speed_kmh) and speed_kmh > 0):
        raise PtctrlError(f"cruise speed must be positive, got {speed_kmh} km/h")
    v = parameter_values(plant, params)
    p = plant.parameter_vector(params)
    speed = kmh_to_m_s(speed_kmh)
    reasons = []
    for stator in ("free", "locked"):
        modes = cruise_modes(gear, lockup, stator)
        dae = plant.dae(modes)
        held = {
            "engine.spark_advance": 0.45 if spark == "mbt" else float(spark),
            "engine.phi": 1.0,
            "engine.egr_area": 0.0,
            "converter.lockup_capacity": LOCKUP_CAPACITY if lockup == "locked" else 0.0,
            "brake.command": 0.0,
            "vehicle.grade": 0.0,
            "vehicle.wind": 0.0,
            ENGINE_TORQUE: 0.0,
            "vehicle.v": speed,
            "vehicle.s": 0.0,
            "vehicle.h": 0.0,
        }
        held = {k: val for k, val in held.items() if k in dae.u_names or k in dae.x_names}
        steady = [n for n in dae.x_names if n not in _HELD_STATES]
        problem = TrimProblem(
            plant, modes=modes, fix=list(held), free=["engine.throttle"], steady=steady
        )
        op, error = None, ""
        for guess in _guesses(v, gear, lockup, stator, speed):
            try:
                op = _solve_with_spark(problem, dict(held), p, guess, spark, tol)
                break
            except OperatingPointError as exc:
                error = str(exc).split(";")[0]
        if op is None:
            reasons.append(f"stator {stator}: {error}")
            continue
        why = _consistent(plant, op)
        if not why:
            return op
        reasons.append(f"stator {stator}: {why}")
    raise OperatingPointError(
        f"no consistent cruise point in gear {gear} at {speed_kmh:g} km/h with the lock-up "
        f"{lockup}: " + "; ".join(reasons)
    )


def _solve_with_spark(
    problem: TrimProblem,
    held: dict[str, float],
    p: np.ndarray,
    guess: Mapping[str, float],
    spark: float | str,
    tol: float,
) -> OperatingPoint:
    op = problem.solve(held, p, guess, tol)
    if spark != "mbt":
        return op
    for _ in range(20):
        mbt = op["engine.spark_mbt"]
        if abs(mbt - held["engine.spark_advance"]) < 1e-6:
            return op
        held["engine.spark_advance"] = mbt
        op = problem.solve(held, p, {**op.x, **op.z, **op.u}, tol)
    raise OperatingPointError("spark advance did not settle at MBT in 20 iterations")
