"""The powertrain's initial state: idling at rest in first gear with the brake held.

With the mean-value engine that state is an equilibrium, found by trim. The crank-angle
engine never is one (its state follows the four-stroke cycle), so its idle is the
mean-value idle of the same car — the driveline, converter and manifold states, which
both engines share — settled on the multi-cycle plant until the cycle-to-cycle
transient from the trim has died out. Both return ``(x0, modes)`` for a run.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ptctrl.errors import SimulationError
from ptctrl.linearize import find_operating_point
from ptctrl.plant import Plant

__all__ = [
    "IDLE_INPUTS",
    "STANDSTILL_MODES",
    "is_cycle_resolved",
    "settled_idle_state",
    "standstill_state",
]

#: Modes at a standstill with the engine idling in first gear.
STANDSTILL_MODES = {
    "gearbox.gear": "1",
    "gearbox.phase": "engaged",
    "brake.state": "stuck",
    "converter.stator": "locked",
}

#: Inputs while idling at rest (brake at 60 %, closed throttle).
IDLE_INPUTS = {
    "engine.throttle": 0.0,
    "brake.command": 0.6,
    "engine.spark_advance": 0.42,
    "engine.phi": 1.0,
    "engine.egr_area": 0.0,
    "vehicle.wind": 0.0,
    "converter.lockup_capacity": 0.0,
}

#: Seconds of settling the crank-angle engine's idle (about nine engine cycles at
#: 750 rpm; the IMEP of consecutive cycles then differs by well under 1 %).
SETTLE_S = 1.5


def is_cycle_resolved(plant: Plant) -> bool:
    """Whether ``plant``'s engine is the crank-angle-resolved one (no steady state)."""
    from ptctrl.plant.engine.multicycle import MultiCycleEngine

    return isinstance(plant.components.get("engine"), MultiCycleEngine)


def _idle_inputs(names: tuple[str, ...], grade: float) -> dict[str, float]:
    values = {**IDLE_INPUTS, "vehicle.grade": grade}
    return {n: values[n] for n in names if n in values}


def standstill_state(
    plant: Plant, params: Mapping[str, float], *, grade: float = 0.0
) -> tuple[dict[str, float], dict[str, str]]:
    """Idle at rest in first gear, brake held: ``(x0, modes)`` for a run.

    Parameters
    ----------
    plant
        A powertrain of :func:`~ptctrl.powertrain.build_powertrain` (either engine).
    params
        Its parameter values (e.g. :func:`~ptctrl.powertrain.default_parameters`).
    grade
        Road grade [rad] the car is held on.

    Returns
    -------
    x0, modes
        Full state by path and the mode of every mode variable.
    """
    if is_cycle_resolved(plant):
        return settled_idle_state(plant, params, grade=grade)
    dae = plant.dae(STANDSTILL_MODES)
    fix = {n: 0.0 for n in ("vehicle.s", "vehicle.h")}
    fix |= _idle_inputs(dae.u_names, grade)
    missing = [n for n in dae.u_names if n not in fix]
    if missing:
        raise SimulationError(f"no idle value for the input(s) {', '.join(missing)}")
    steady = [n for n in dae.x_names if n not in ("vehicle.s", "vehicle.h")]
    guess = {
        "engine.w": 80.0,
        "converter.Q": 0.02,
        "engine.p_m": 3.0e4,
        "engine.T_m": 293.0,
        "engine.p_exh": 1.02e5,
    }
    op = find_operating_point(
        plant,
        params,
        modes=STANDSTILL_MODES,
        fix=fix,
        guess={k: v for k, v in guess.items() if k in dae.x_names},
        steady=steady,
        tol=1e-6,  # residuals are in Pa/s and rad/s²
    )
    full = dict(
        zip(plant.state_names, np.array(dae.expand(op.x_vector, op.p)).ravel(), strict=True)
    )
    return full, dict(STANDSTILL_MODES)


def settled_idle_state(
    plant: Plant,
    params: Mapping[str, float],
    *,
    grade: float = 0.0,
    settle_s: float = SETTLE_S,
) -> tuple[dict[str, float], dict[str, str]]:
    """The crank-angle engine's idle at rest: the mean-value idle, settled.

    The mean-value powertrain with the same driveline parameters is trimmed at idle; its
    driveline, converter and manifold states start the multi-cycle plant (the cylinders
    start from their declared states), which then idles ``settle_s`` seconds with the
    brake held. The final state and modes (including every cylinder's stroke) are the
    start of the run.

    Parameters
    ----------
    plant
        A powertrain with the multi-cycle engine.
    params
        Its parameter values.
    grade
        Road grade [rad].
    settle_s
        Settling time [s].
    """
    from ptctrl.powertrain.builder import build_powertrain, mean_value_parameters, solver_defaults
    from ptctrl.sim.simulator import Simulator

    mvem = build_powertrain("mvem", lockup="converter.lockup_capacity" in plant.input_names)
    x_mvem, _ = standstill_state(mvem, mean_value_parameters(params), grade=grade)
    engine_states = ("engine.w", "engine.p_m", "engine.T_m", "engine.x_egr", "engine.p_exh")
    x0 = {
        k: v
        for k, v in x_mvem.items()
        if k in plant.state_names and (not k.startswith("engine.") or k in engine_states)
    }
    sim = Simulator(plant, params, solver_defaults("multicycle"))
    inputs = _idle_inputs(plant.input_names, grade)
    u = np.array([inputs.get(n, 0.0) for n in plant.input_names])
    sim.reset(0.0, x0, modes=STANDSTILL_MODES, u=u)
    sim.advance(settle_s)
    return sim.state_dict(), dict(sim.modes)
