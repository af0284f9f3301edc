"""``simulate``: run a plant from an initial state under given inputs."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np

from ptctrl.errors import SimulationError
from ptctrl.plant.plant import Plant
from ptctrl.sim.inputs import SignalLike, as_signal, input_vector
from ptctrl.sim.result import SimulationResult
from ptctrl.sim.simulator import Simulator, SolverOptions

__all__ = ["simulate"]


def simulate(
    plant: Plant,
    params: Mapping[str, float] | None = None,
    inputs: Mapping[str, SignalLike] | None = None,
    t_final: float = 1.0,
    *,
    x0: Mapping[str, float] | None = None,
    modes: Mapping[str, str] | None = None,
    dt: float = 1e-2,
    mode_schedule: Sequence[tuple[float, Mapping[str, str]]] = (),
    options: SolverOptions | None = None,
) -> SimulationResult:
    """Simulate ``plant`` from ``t = 0`` to ``t_final``.

    Parameters
    ----------
    plant
        Assembled plant.
    params
        Parameter values by path; unnamed parameters take their defaults.
    inputs
        Value of every plant input by path: a constant, a callable ``f(t)`` or a
        ``(times, values)`` table. Inputs are sampled at the output grid and held
        between samples (zero-order hold, as a controller would apply them); tables also
        add their breakpoints to the grid.
    t_final
        End time [s].
    x0
        Initial values of states by full-state path (others take their declared start).
    modes
        Initial modes by path (others take their declared initial value); the
        simulator switches them at once if the state contradicts them.
    dt
        Output (and input-hold) interval [s].
    mode_schedule
        Commanded mode changes ``(t, {path: value})``, e.g. gear shifts.
    options
        Integrator and event settings.

    Returns
    -------
    SimulationResult
        Every named signal at every output time, and the events.

    Raises
    ------
    SimulationError
        On missing or unknown inputs and on integration failure (with time, mode, state).
    """
    inputs = dict(inputs or {})
    unknown = sorted(set(inputs) - set(plant.input_names))
    if unknown:
        raise SimulationError(
            f"unknown inputs {unknown}; the plant's inputs are {list(plant.input_names)}"
        )
    missing = [n for n in plant.input_names if n not in inputs]
    if missing:
        raise SimulationError(f"no value given for inputs {missing}")
    if not (np.isfinite(t_final) and t_final > 0) or not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"t_final ({t_final}) and dt ({dt}) must be positive and finite")
    signals = {n: as_signal(n, v) for n, v in inputs.items()}

    grid = [*list(np.arange(0.0, t_final, dt)), t_final]
    extra = [t for s in signals.values() for t in s.breakpoints if 0 < t < t_final]
    schedule = sorted(((float(t), dict(m)) for t, m in mode_schedule), key=lambda e: e[0])
    extra += [t for t, _ in schedule if 0 < t < t_final]
    grid = np.unique(np.round(np.concatenate([grid, extra]), 12))

    wall0 = time.perf_counter()
    sim = Simulator(plant, params, options)
    sim.reset(0.0, x0, modes, input_vector(plant.input_names, signals, 0.0))
    pending = [e for e in schedule if e[0] <= 0.0]
    for _, m in pending:
        sim.command_modes(m, cause="schedule")
    schedule = [e for e in schedule if e[0] > 0.0]

    t_rec: list[float] = []
    rows: list[np.ndarray] = []
    mode_rec: list[dict[str, str]] = []
    energy: list[np.ndarray] = []
    energy_parts: list[np.ndarray] = []
    integrals: list[np.ndarray] = []

    def record() -> None:
        t_rec.append(sim.t)
        rows.append(sim.signals())
        mode_rec.append(dict(sim.modes))
        parts = sim.energy_by_component()
        energy_parts.append(parts)
        integrals.append(sim.energy_integral.copy())
        energy.append(parts.sum(axis=1))

    record()
    for t_next in grid[1:]:
        n_before = len(sim.events)
        sim.advance(float(t_next))
        if len(sim.events) > n_before:
            pass  # event instants inside the step are recorded by the next sample
        while schedule and schedule[0][0] <= t_next + 1e-12:
            record()
            sim.command_modes(schedule.pop(0)[1], cause="schedule")
        sim.set_inputs(input_vector(plant.input_names, signals, float(t_next)))
        record()
        if not np.all(np.isfinite(rows[-1])):
            bad = [
                n
                for n, v in zip(sim.tools().dae.signal_names, rows[-1], strict=True)
                if not np.isfinite(v)
            ]
            raise SimulationError(
                f"non-finite signals {bad[:5]} at t = {sim.t:.9g} s in mode {sim.modes}"
            )
    wall = time.perf_counter() - wall0
    names = sim.tools().dae.signal_names
    return SimulationResult(
        t=np.array(t_rec),
        names=names,
        values=np.vstack(rows),
        modes=tuple(mode_rec),
        events=tuple(sim.events),
        energy=np.vstack(energy),
        wall_time_s=wall,
        energy_components=sim.tools().dae.energy_names,
        energy_by_component=np.stack(energy_parts),
        energy_integral=np.stack(integrals),
    )
