"""The powertrain's initial state in motion: a trimmed steady state at a trace's speed and
acceleration, for a run that starts mid-cycle (``ptctrl closed-loop --start S``).

A car at speed ``v`` accelerating at ``a`` is in no steady state, but its powertrain is
close to the steady state at ``v`` on the *equivalent grade* whose extra grade force is
the inertia force ``m_eff·a`` (``m_eff``: the vehicle mass plus the inertias turning
rigidly with the wheels, :func:`effective_mass`): the tractive force, the engine torque,
the converter's slip and the manifold pressure are those of the accelerating car at that
instant. So the trim
(:class:`~ptctrl.linearize.TrimProblem`, as the idle of
:func:`~ptctrl.powertrain.standstill.standstill_state`) holds ``vehicle.v`` and solves the
throttle on that grade, in the given gear with the converter open; where the trace
decelerates faster than the car coasts, the throttle is closed and the brake is solved
instead. The spark is the engine's MBT advance (the baseline ECU's), found by repeating
the trim at the MBT advance of the last one. The mode combination (stator, power flow,
brake) is the one the simulator finds consistent with the trimmed state; the trim is
repeated in it until the two agree.

Only the mean-value engine has such a steady state; the crank-angle engine
(:func:`~ptctrl.powertrain.standstill.is_cycle_resolved`) is refused with one clear line.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ptctrl.errors import OperatingPointError, SimulationError
from ptctrl.linearize import TrimProblem
from ptctrl.plant import Plant
from ptctrl.plant.driveline import RoadLoad
from ptctrl.powertrain.standstill import is_cycle_resolved

__all__ = ["MOVING_INPUTS", "effective_mass", "equivalent_grade", "moving_state"]

#: Inputs held in the trim besides the solved pedal (MBT spark replaces the first guess).
MOVING_INPUTS = {
    "engine.throttle": 0.0,
    "brake.command": 0.0,
    "engine.spark_advance": 0.42,
    "engine.phi": 1.0,
    "engine.egr_area": 0.0,
    "vehicle.wind": 0.0,
    "converter.lockup_capacity": 0.0,
}

#: Speed [m/s] below which a trace counts as at rest (a standstill start instead).
AT_REST = 0.1


def _value(params: Mapping[str, float], path: str, default: float = 0.0) -> float:
    return float(params.get(path, default))


def effective_mass(params: Mapping[str, float], gear: int) -> float:
    """Vehicle mass plus the rotating inertias turning rigidly with the wheels in
    ``gear``, reflected to the wheel [kg]: ``m + (J_w + J_os i_f² + I_t (i_g i_f)²)/r²``
    (wheels, output shaft behind the final drive, turbine).

    The engine and the pump are left out: the open converter decouples them, and at the
    instant the trim stands for the engine is in torque balance with the pump (the
    steady state), so the converter passes all the engine's torque to the wheels. With
    them in, the trimmed converter torque would carry their inertia torque as well, and
    the car would start out accelerating faster than the trace.
    """
    r = _value(params, "tire.r", 0.3)
    i_f = _value(params, "final_drive.ratio", 1.0)
    i_g = _value(params, f"gearbox.ratio_{gear}", 1.0)
    rotating = (
        _value(params, "wheel.J")
        + _value(params, "output_shaft.J") * i_f**2
        + _value(params, "converter.I_t") * (i_g * i_f) ** 2
    )
    return _value(params, "vehicle.m") + rotating / r**2


def equivalent_grade(
    params: Mapping[str, float],
    *,
    speed: float,
    acceleration: float,
    gear: int,
    grade: float = 0.0,
) -> float:
    """The grade [rad] on which the car steady at ``speed`` [m/s] needs the tractive force
    of the car accelerating at ``acceleration`` [m/s²] on ``grade`` [rad]: the grade and
    rolling forces (:class:`~ptctrl.plant.driveline.RoadLoad`) grow by ``m_eff·a``
    (:func:`effective_mass`).

    Raises
    ------
    SimulationError
        No grade gives that force (the acceleration is beyond about ±1 g).
    """
    road = RoadLoad.from_parameters(params)

    def force(alpha: float) -> float:
        return float(road.gravity(alpha) + road.rolling(speed, alpha))

    target = force(grade) + effective_mass(params, gear) * acceleration
    alpha = grade
    for _ in range(30):  # Newton: the force is m g sin α plus a little rolling, cos α
        f = force(alpha) - target
        if abs(f) < 1e-9 * road.m * road.g:
            break
        df = (force(alpha + 1e-6) - force(alpha - 1e-6)) / 2e-6
        alpha = float(np.clip(alpha - f / df, -1.5, 1.5))
    if abs(force(alpha) - target) > 1e-6 * road.m * road.g:
        raise SimulationError(
            f"start acceleration {acceleration:g} m/s² on grade {grade:g} rad: no "
            "equivalent grade (beyond about ±1 g)"
        )
    return alpha


def _modes(gear: int, stator: str, flow: str) -> dict[str, str]:
    return {
        "gearbox.gear": str(gear),
        "gearbox.phase": "engaged",
        "gearbox.power_flow": flow,
        "final_drive.power_flow": flow,
        "converter.lockup": "open",
        "converter.stator": stator,
        "brake.state": "slip_forward",
    }


def moving_state(
    plant: Plant,
    params: Mapping[str, float],
    *,
    speed: float,
    acceleration: float = 0.0,
    gear: int,
    grade: float = 0.0,
) -> tuple[dict[str, float], dict[str, str], dict[str, float]]:
    """The trimmed state of the car at ``speed`` accelerating at ``acceleration`` in
    ``gear``, converter open: ``(x0, modes, inputs)`` for a run.

    Parameters
    ----------
    plant
        A mean-value powertrain of :func:`~ptctrl.powertrain.build_powertrain`.
    params
        Its parameter values (e.g. :func:`~ptctrl.powertrain.default_parameters`).
    speed
        Vehicle speed [m/s] (> 0).
    acceleration
        Vehicle acceleration [m/s²] the state is consistent with.
    gear
        Engaged gear (1–4).
    grade
        Road grade [rad] of the run.

    Returns
    -------
    x0, modes, inputs
        Full state by path (``vehicle.s = 0``), the mode of every mode variable and the
        trimmed inputs by path (``engine.throttle``, ``brake.command``, the MBT
        ``engine.spark_advance``, ...; ``vehicle.grade`` the run's, not the equivalent
        one): a controller that starts with them starts without a bump.

    Raises
    ------
    SimulationError
        The crank-angle engine (no steady state; one line naming the plant), a speed at
        rest, or no trim.
    """
    if is_cycle_resolved(plant):
        raise SimulationError(
            "a mid-cycle start in motion is trimmed on the mean-value engine only; the "
            "multicycle plant starts at a standstill (give a --start where the trace is "
            "at rest, or --plant mvem)"
        )
    if not speed > AT_REST:
        raise SimulationError(f"moving start at {speed:g} m/s: the car is at rest")
    from ptctrl.sim.simulator import Simulator

    theta = equivalent_grade(params, speed=speed, acceleration=acceleration, gear=gear, grade=grade)
    pvec = plant.parameter_vector(params)
    r = _value(params, "tire.r", 0.3)
    i_f = _value(params, "final_drive.ratio", 1.0)
    w_t = speed / r * i_f * _value(params, f"gearbox.ratio_{gear}", 1.0)
    road = RoadLoad.from_parameters(params)
    tractive = float(road.gravity(theta) + road.rolling(speed, theta) + road.aerodynamic(speed))
    # the candidates in the order the tractive force at the wheel suggests: driving, the
    # engine pulls (faster than the turbine); slowing, the wheels drag it (slower), with a
    # little throttle or, beyond its drag, the brake
    drive = [("engine.throttle", "locked", "forward"), ("engine.throttle", "free", "forward")]
    slow = [("engine.throttle", "free", "reverse"), ("brake.command", "free", "reverse")]
    candidates = drive + slow if tractive >= 0.0 else slow + drive
    problems: dict[tuple[str, ...], TrimProblem] = {}
    failures: list[str] = []
    for pedal, stator, flow in candidates:
        ahead = flow == "forward"
        guess: dict[str, float] = {
            "engine.w": max(w_t * (1.15 if ahead else 0.95), 85.0),
            "converter.w_p": max(w_t * (1.15 if ahead else 0.95), 85.0),
            "converter.w_t": w_t,
            "converter.w_s": 0.0 if stator == "locked" else 0.6 * w_t,
            "converter.Q": 0.02 if ahead else -0.01,
            "output_shaft.w": speed / r * i_f,
            "wheel.w": speed / r,
            "engine.p_m": 4.0e4 if ahead else 2.0e4,
            "engine.T_m": 300.0,
            "engine.p_exh": 1.03e5,
            "engine.x_egr": 0.0,
            pedal: 0.15 if pedal == "engine.throttle" else 0.05,
        }
        spark = MOVING_INPUTS["engine.spark_advance"]
        modes = _modes(gear, stator, flow)
        for _ in range(6):  # the spark and the modes settle in two or three rounds
            key = (pedal, *modes.values())
            if key not in problems:
                dae = plant.dae(modes)
                fix_names = [
                    *(n for n in ("vehicle.v", "vehicle.s", "vehicle.h") if n in dae.x_names),
                    *(n for n in dae.u_names if n != pedal),
                ]
                steady = [n for n in dae.x_names if n not in ("vehicle.s", "vehicle.h")]
                problems[key] = TrimProblem(
                    plant, modes=modes, fix=fix_names, free=(pedal,), steady=steady
                )
            problem = problems[key]
            held = {**MOVING_INPUTS, "engine.spark_advance": spark, "vehicle.grade": theta}
            held |= {"vehicle.v": speed, "vehicle.s": 0.0, "vehicle.h": 0.0}
            try:
                op = problem.solve(
                    held,
                    pvec,
                    {k: v for k, v in guess.items() if k in problem.unknown_names},
                    tol=1e-6,
                )
            except OperatingPointError as exc:
                failures.append(f"{pedal} {stator}/{flow}: {exc.args[0].split(';')[0]}")
                break
            if not 0.0 <= op.u[pedal] <= 1.0:
                failures.append(f"{pedal} {stator}/{flow}: {pedal} = {op.u[pedal]:.3g}")
                break  # the other pedal (or power flow) holds this state
            dae = problem.dae
            x_full = dict(
                zip(
                    plant.state_names,
                    np.array(dae.expand(op.x_vector, op.p)).ravel(),
                    strict=True,
                )
            )
            u = np.array([float(op.u.get(n, held.get(n, 0.0))) for n in plant.input_names])
            sim = Simulator(plant, params)
            sim.reset(0.0, x_full, modes=modes, u=u)
            consistent = {k: sim.modes[k] for k in modes}
            new_spark = float(op["engine.spark_mbt"])
            if consistent == modes and abs(new_spark - spark) < 1e-3:
                inputs = {**dict(op.u), "vehicle.grade": grade}
                return x_full, dict(sim.modes), inputs
            # again in the modes the simulator finds, at the MBT spark of this state
            guess |= dict(op.x) | {pedal: op.u[pedal]}
            modes, spark = {**modes, **consistent}, new_spark
        else:
            failures.append(f"{pedal} {stator}/{flow}: the modes or the spark did not settle")
    raise SimulationError(
        f"no trimmed state at {speed:g} m/s, {acceleration:g} m/s² in gear {gear}: "
        + "; ".join(failures)
    )
