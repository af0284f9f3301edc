"""Study ``tc-dyno``: the converter dynamometer test from forward to reverse flow.

Reproduces thesis §3.1.2, Figs. 3.9–3.12, on the bench of
:func:`ptctrl.examples.converter_dyno.converter_dynamometer`: the pump dynamometer holds
the pump shaft torque (constant, then a ramp down to braking), the turbine dynamometer
loads the turbine with −200 N·m and hands over to speed control at t = 10 s, driving the
turbine above the pump speed. The flow reverses, the speed ratio exceeds one and the
turbine shaft drives the pump.

Outputs (in the study folder):

``torques.png``
    pump and turbine shaft torques with their references (Figs. 3.9, 3.10);
``speeds.png``
    pump, turbine and stator speeds and the speed ratio (Fig. 3.12);
``flow.png``
    the flow ``Q`` (Fig. 3.11);
``stator.png``
    stator speed, one-way-clutch mode and reaction torque;
``power.png``
    shaft powers into the converter and the fluid loss;
``trajectory.csv``
    the main signals, derived quantities and modes at every output time;
``summary.json``
    flow reversal time, maximum speed ratio, minimum stator speed, energy numbers, the
    scenario and the hand-over point.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ptctrl.examples.converter_dyno import (
    PUMP_TORQUE_REF,
    TURBINE_SPEED_REF,
    TURBINE_TORQUE_REF,
    DynamometerExample,
    converter_dynamometer,
)
from ptctrl.plant import Plant
from ptctrl.sim import SimulationResult
from ptctrl.study.base import Study, StudyContext, StudyOutput

__all__ = [
    "ENERGY_NOTE",
    "STUDY",
    "energy_numbers",
    "flow_reversals",
    "run",
    "state_rates",
    "summarize",
]

#: Output (and reference-hold) interval [s] of the full and the quick run. The energy
#: residual is first order in this step (see :func:`energy_numbers`): 0.01 s keeps it near
#: 2e-4 of the throughput, 0.02 s would give about 1e-3.
DT_FULL = DT_QUICK = 0.01
#: End time [s] of the full and of the quick run (the hand-over is at 10 s, the flow
#: reverses near 11 s and the reverse-flow state is settled by about 14 s).
T_FINAL_FULL, T_FINAL_QUICK = 20.0, 14.0

ENERGY_NOTE = (
    "Residuals are trapezoidal quadrature errors of the sampled power flows. The "
    "references are held between samples, so each sample brings a small step of the "
    "drive currents (amplified by the derivative action, which decays within T_d = 1 ms); "
    "the sampled trapezoid cannot resolve these, which makes the residual first order in "
    "the output step (halving dt halves it). The model itself is energy consistent."
)

_W_P, _W_T, _W_S, _Q = "converter.w_p", "converter.w_t", "converter.w_s", "converter.Q"
_TAU_P, _TAU_T = "pump_torque.tau", "turbine_torque.tau"


def _trapz(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoidal integral (instants listed twice at events add nothing)."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def state_rates(
    plant: Plant, params: Mapping[str, float], res: SimulationResult, names: Sequence[str]
) -> np.ndarray:
    """Model derivatives of mode states at every sample of ``res``.

    Evaluates ``ẋ = f(x, z, u, p)`` of each sample's mode combination with the recorded
    states, algebraic variables and (held) inputs, so the rates do not depend on the
    sample spacing (unlike finite differences of the trajectory).

    Parameters
    ----------
    plant
        The simulated plant.
    params
        Its parameter values by path.
    res
        Simulation result of ``plant``.
    names
        State paths (e.g. ``"converter.Q"``); a name that is not a state of some mode
        gives NaN at that mode's samples.

    Returns
    -------
    numpy.ndarray
        ``(len(res.t), len(names))`` rates in state unit per second.
    """
    p = plant.parameter_vector(params)
    out = np.full((len(res.t), len(names)), np.nan)
    groups: dict[tuple[tuple[str, str], ...], list[int]] = defaultdict(list)
    for i, modes in enumerate(res.modes):
        groups[tuple(sorted(modes.items()))].append(i)
    for key, idx in groups.items():
        dae = plant.dae(dict(key))
        n = len(idx)

        def column(names_: tuple[str, ...], rows: list[int] = idx, n_: int = n) -> np.ndarray:
            if not names_:
                return np.zeros((0, n_))
            return np.vstack([res[name][rows] for name in names_])

        fn = dae.f.map(n)
        xdot = np.array(
            fn(
                column(dae.x_names),
                column(dae.z_names),
                column(dae.u_names),
                np.tile(p.reshape(-1, 1), (1, n)),
            )
        )
        for j, name in enumerate(names):
            if name in dae.x_names:
                out[idx, j] = xdot[dae.x_names.index(name)]
    return out


def flow_reversals(t: np.ndarray, q: np.ndarray) -> list[dict[str, float | str]]:
    """Sign changes of the flow between consecutive nonzero samples.

    Returns
    -------
    list of dict
        ``{"t": crossing time [s] (linear interpolation), "direction": "forward->reverse"
        or "reverse->forward", "index": sample index before the crossing}``.
    """
    nz = np.flatnonzero(q != 0.0)
    out: list[dict[str, float | str]] = []
    for a, b in itertools.pairwise(nz):
        if np.sign(q[a]) != np.sign(q[b]):
            tc = t[a] + (t[b] - t[a]) * q[a] / (q[a] - q[b])
            direction = "forward->reverse" if q[a] > 0 else "reverse->forward"
            out.append({"t": float(tc), "direction": direction, "index": int(a)})
    return out


def energy_numbers(res: SimulationResult) -> dict[str, float]:
    """Energy bookkeeping of a bench run [J] (trapezoidal integration of the samples).

    Whole bench (``res.energy``): the drives supply ``supplied`` (electrical power), the
    bench stores ``stored_change`` (kinetic energy of converter and dynamometer
    inertias, plus potential) and dissipates ``dissipated`` (armature copper loss,
    dynamometer viscous loss, converter fluid loss);
    ``residual = supplied − stored_change − dissipated``.

    Converter alone: ``shaft_in_pump`` = ∫τ_p w_p, ``shaft_in_turbine`` = ∫τ_t w_t
    (power into the converter through its shafts, measured at the torque sensors),
    ``converter_loss`` = ∫P_loss, ``converter_stored_change`` (its kinetic energy,
    including the fluid) and ``converter_residual``.

    ``throughput`` = ∫(|τ_p w_p| + |τ_t w_t|) dt scales both residuals
    (``relative_residual``, ``converter_relative_residual``); see :data:`ENERGY_NOTE` for
    what the residuals measure. ``reverse_turbine_shaft_in`` and
    ``reverse_pump_shaft_in`` are the shaft energies while ``Q < 0``.
    """
    t, e = res.t, res.energy
    supplied, dissipated = _trapz(t, e[:, 3]), _trapz(t, e[:, 2])
    stored = e[:, 0] + e[:, 1]
    p_pump, p_turbine = res[_TAU_P] * res[_W_P], res[_TAU_T] * res[_W_T]
    throughput = _trapz(t, np.abs(p_pump)) + _trapz(t, np.abs(p_turbine))
    out = {
        "supplied": supplied,
        "dissipated": dissipated,
        "stored_change": float(stored[-1] - stored[0]),
        "shaft_in_pump": _trapz(t, p_pump),
        "shaft_in_turbine": _trapz(t, p_turbine),
        "converter_loss": _trapz(t, res["converter.P_loss"]),
        "throughput": throughput,
    }
    out["residual"] = out["supplied"] - out["stored_change"] - out["dissipated"]
    out["relative_residual"] = out["residual"] / throughput
    parts = res.energy_by_component
    if parts is not None and "converter" in res.energy_components:
        k = res.energy_components.index("converter")
        kinetic = parts[:, 0, k] + parts[:, 1, k]
        out["converter_stored_change"] = float(kinetic[-1] - kinetic[0])
        out["converter_residual"] = (
            out["shaft_in_pump"]
            + out["shaft_in_turbine"]
            - out["converter_stored_change"]
            - out["converter_loss"]
        )
        out["converter_relative_residual"] = out["converter_residual"] / throughput
    reverse = res[_Q] < 0.0
    out["reverse_turbine_shaft_in"] = _trapz(t, np.where(reverse, p_turbine, 0.0))
    out["reverse_pump_shaft_in"] = _trapz(t, np.where(reverse, p_pump, 0.0))
    return out


def summarize(example: DynamometerExample, res: SimulationResult) -> dict[str, Any]:
    """Key figures of a bench run (JSON-able).

    ``max_speed_ratio`` is taken over ``t >= t_switch`` (before, the speed ratio is that
    of torque multiplication and of the start-up); the minimum stator speed over the
    whole run.
    """
    t, q = res.t, res[_Q]
    t_switch = example.handover["t_switch"]
    w_p, w_t, w_s = res[_W_P], res[_W_T], res[_W_S]
    after = t >= t_switch
    sr = np.divide(w_t, w_p, out=np.full_like(w_t, np.nan), where=np.abs(w_p) > 1e-6)
    reversals = flow_reversals(t, q)
    first_reverse = next((r for r in reversals if r["direction"] == "forward->reverse"), None)
    q_rate = state_rates(example.plant, example.params, res, [_Q])[:, 0]
    dq = np.abs(np.diff(q))
    stator = res.mode("converter.stator")
    stator_events = [e for e in res.events if e.path == "converter.stator"]
    final = {
        name: float(res[name][-1])
        for name in (_W_P, _W_T, _W_S, _Q, _TAU_P, _TAU_T, "converter.P_loss")
    }
    final["speed_ratio"] = float(sr[-1])
    return {
        "t_flow_reversal_s": None if first_reverse is None else first_reverse["t"],
        "flow_reversals": reversals,
        "flow_sign_changes": len(reversals),
        "max_speed_ratio": float(np.nanmax(sr[after])),
        "t_max_speed_ratio_s": float(t[after][np.nanargmax(sr[after])]),
        "min_stator_speed_rad_s": float(np.min(w_s)),
        "max_stator_speed_rad_s": float(np.max(w_s)),
        "min_pump_speed_rad_s": float(np.min(w_p)),
        "min_turbine_speed_rad_s": float(np.min(w_t)),
        "stator_free_fraction": float(np.mean(stator == "free")),
        "stator_events": [{"t": e.t, "to": e.after} for e in stator_events],
        "max_abs_dQ_dt_m3_s2": float(np.nanmax(np.abs(q_rate))),
        "max_abs_dQ_per_sample_m3_s": float(np.max(dq)) if len(dq) else 0.0,
        "energy_J": energy_numbers(res),
        "energy_note": ENERGY_NOTE,
        "final": final,
        "handover": dict(example.handover),
        "n_samples": len(t),
        "wall_time_s": res.wall_time_s,
        "real_time_factor": res.real_time_factor,
    }


def _scenario(example: DynamometerExample, dt: float) -> dict[str, Any]:
    gains = {
        k: v
        for k, v in example.params.items()
        if k.split(".")[0] in ("pump_pid", "torque_pid", "speed_pid")
    }
    references = {
        name: {"t": list(map(float, tab[0])), "value": list(map(float, tab[1]))}
        for name, tab in example.inputs.items()
        if isinstance(tab, tuple)
    }
    return {
        "title": example.title,
        "t_final_s": example.t_final,
        "dt_s": dt,
        "references": references,
        "gains": gains,
        "parameters": dict(example.params),
        "mode_schedule": [{"t": t, "modes": m} for t, m in example.mode_schedule],
    }


def _shade(ax: Any, t: np.ndarray, reverse: np.ndarray) -> None:
    """Grey band over the reverse-flow samples."""
    if np.any(reverse):
        ax.fill_between(
            t,
            0,
            1,
            where=reverse,
            transform=ax.get_xaxis_transform(),
            color="0.85",
            alpha=0.6,
            lw=0,
            label="reverse flow",
        )


def _figures(
    context: StudyContext, example: DynamometerExample, res: SimulationResult, info: dict
) -> list[Any]:
    import matplotlib.pyplot as plt

    t = res.t
    t_switch = example.handover["t_switch"]
    t_rev = info["t_flow_reversal_s"]
    reverse = res[_Q] < 0.0
    before = t <= t_switch

    def marks(ax: Any) -> None:
        _shade(ax, t, reverse)
        ax.axvline(t_switch, color="C3", lw=0.8, ls="--", label="torque → speed control")
        if t_rev is not None:
            ax.axvline(t_rev, color="k", lw=0.8, ls=":", label="flow reversal")
        ax.grid(True, alpha=0.3)

    files = []
    # torques (Figs. 3.9, 3.10)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.5))
    a1.plot(t, res[PUMP_TORQUE_REF], "C7", lw=1, ls="--", label="reference")
    a1.plot(t, res[_TAU_P], "C0", lw=1.4, label="τ_p (pump shaft)")
    a1.set_ylabel("pump torque [N·m]")
    a2.plot(t[before], res[TURBINE_TORQUE_REF][before], "C7", lw=1, ls="--", label="reference")
    a2.plot(t, res[_TAU_T], "C1", lw=1.4, label="τ_t (turbine shaft)")
    a2.plot(t, -res[_TAU_P], "C0", lw=0.8, alpha=0.6, label="−τ_p")
    a2.set_ylabel("turbine torque [N·m]")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        marks(ax)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("Shaft torques on the converter (thesis Figs. 3.9, 3.10)")
    files.append(context.save_figure(fig, "torques.png"))

    # speeds and speed ratio (Fig. 3.12)
    sr = np.divide(res[_W_T], res[_W_P], out=np.full_like(t, np.nan), where=res[_W_P] > 1.0)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.5))
    a1.plot(t, res[_W_P], "C0", lw=1.4, label="w_p pump")
    a1.plot(t, res[_W_T], "C1", lw=1.4, label="w_t turbine")
    a1.plot(t, res[_W_S], "C2", lw=1.0, label="w_s stator")
    a1.plot(t[~before], res[TURBINE_SPEED_REF][~before], "C7", lw=1, ls="--", label="w_t ref")
    a1.set_ylabel("speed [rad/s]")
    a2.plot(t, sr, "C4", lw=1.4, label="SR = w_t / w_p")
    a2.axhline(1.0, color="0.4", lw=0.8)
    a2.set_ylabel("speed ratio [-]")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        marks(ax)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("Speeds and speed ratio (thesis Fig. 3.12)")
    files.append(context.save_figure(fig, "speeds.png"))

    # flow (Fig. 3.11)
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    ax.plot(t, res[_Q] * 1e3, "C0", lw=1.4, label="Q")
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.set_ylabel("flow Q [L/s]")
    ax.set_xlabel("time [s]")
    marks(ax)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("Fluid flow (thesis Fig. 3.11)")
    files.append(context.save_figure(fig, "flow.png"))

    # stator
    fig, (a1, a2, a3) = plt.subplots(3, 1, sharex=True, figsize=(7.5, 6.0))
    a1.plot(t, res[_W_S], "C2", lw=1.4)
    a1.set_ylabel("w_s [rad/s]")
    a2.step(t, (res.mode("converter.stator") == "free").astype(float), "C2", where="post")
    a2.set_yticks([0, 1], ["locked", "free"])
    a2.set_ylabel("one-way clutch")
    a3.plot(t, res["converter.tau_s"], "C2", lw=1.2)
    a3.set_ylabel("τ_s clutch [N·m]")
    a3.set_xlabel("time [s]")
    for ax in (a1, a2, a3):
        marks(ax)
    fig.suptitle("Stator: speed, one-way clutch mode, clutch torque")
    files.append(context.save_figure(fig, "stator.png"))

    # power flows
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    ax.plot(t, res[_TAU_P] * res[_W_P] / 1e3, "C0", lw=1.4, label="pump shaft τ_p w_p")
    ax.plot(t, res[_TAU_T] * res[_W_T] / 1e3, "C1", lw=1.4, label="turbine shaft τ_t w_t")
    ax.plot(t, res["converter.P_loss"] / 1e3, "C3", lw=1.0, label="fluid loss P_loss")
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.set_ylabel("power into the converter [kW]")
    ax.set_xlabel("time [s]")
    marks(ax)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("Power flows: forward the pump drives, in reverse flow the turbine")
    files.append(context.save_figure(fig, "power.png"))
    return files


def _trajectory(res: SimulationResult) -> Any:
    import pandas as pd

    columns = [
        PUMP_TORQUE_REF,
        TURBINE_TORQUE_REF,
        TURBINE_SPEED_REF,
        _TAU_P,
        _TAU_T,
        _W_P,
        _W_T,
        _W_S,
        _Q,
        "converter.tau_s",
        "converter.P_loss",
        "pump_dyno.i",
        "turbine_dyno.i",
    ]
    df = pd.DataFrame({name: res[name] for name in columns})
    w_p = res[_W_P]
    df["speed_ratio"] = np.divide(
        res[_W_T], w_p, out=np.full_like(w_p, np.nan), where=np.abs(w_p) > 1e-6
    )
    df["P_pump_shaft"] = res[_TAU_P] * w_p
    df["P_turbine_shaft"] = res[_TAU_T] * res[_W_T]
    for key in ("converter.stator", "turbine_switch.select", "speed_pid.state"):
        df[key] = res.mode(key)
    df.insert(0, "time", res.t)
    return df


def run(context: StudyContext) -> StudyOutput:
    """Simulate the bench and write figures, ``trajectory.csv`` and ``summary.json``.

    ``context.quick`` keeps the scenario (forward flow, hand-over at 10 s, reversal and
    the settled reverse flow) and ends it at :data:`T_FINAL_QUICK`;
    ``context.params`` override parameters by path (converter and bench).
    """
    context.out.mkdir(parents=True, exist_ok=True)
    t_final = T_FINAL_QUICK if context.quick else T_FINAL_FULL
    dt = DT_QUICK if context.quick else DT_FULL
    example = converter_dynamometer(t_final=t_final, params=context.params)
    context.progress(
        f"hand-over trim: w_p = {example.handover['w_p']:.1f} rad/s, "
        f"w_t = {example.handover['w_t']:.1f} rad/s, Q = {example.handover['Q']:.4f} m³/s"
    )
    res = example.simulate(dt)
    context.progress(
        f"simulated {t_final:g} s in {res.wall_time_s:.2f} s ({len(res.t)} samples, "
        f"{len(res.events)} events)"
    )
    info = summarize(example, res)
    summary = {"reproduces": STUDY.reproduces, "scenario": _scenario(example, dt), **info}
    files = _figures(context, example, res, info)
    csv = context.path("trajectory.csv")
    _trajectory(res).to_csv(csv, index=False)
    files.append(csv)
    files.append(context.save_json(summary, "summary.json"))
    t_rev = info["t_flow_reversal_s"]
    context.progress(
        "flow reversal at "
        + ("never" if t_rev is None else f"t = {t_rev:.3f} s")
        + f", max speed ratio {info['max_speed_ratio']:.3f}, min stator speed "
        f"{info['min_stator_speed_rad_s']:.3g} rad/s, energy residual "
        f"{info['energy_J']['relative_residual']:.2e} of the throughput"
    )
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="tc-dyno",
    title="Converter dynamometer test: forward to reverse flow (turbine drives the pump)",
    reproduces="thesis Figs. 3.9-3.12",
    run=run,
)
