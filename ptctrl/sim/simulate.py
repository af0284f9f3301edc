"""``simulate``: run a plant from an initial state under given inputs."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np

from ptctrl.errors import ParameterError, SimulationError
from ptctrl.plant.plant import Plant
from ptctrl.sim.inputs import SignalLike, as_signal, input_vector
from ptctrl.sim.options import SolverOptions
from ptctrl.sim.recorder import Recorder
from ptctrl.sim.result import SimulationResult
from ptctrl.sim.simulator import Simulator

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
    ParameterError
        If ``params``, ``inputs``, ``x0`` or ``modes`` is not a mapping by path.
    """
    for name, given in (("params", params), ("inputs", inputs), ("x0", x0), ("modes", modes)):
        if given is not None and not isinstance(given, Mapping):
            raise ParameterError(
                f"simulate: {name} must be a mapping of path to value (e.g. a dict or a "
                f"ParameterSet), not a {type(given).__name__}"
            )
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

    ticks = [*list(np.arange(0.0, t_final, dt)), t_final]
    extra = [t for s in signals.values() for t in s.breakpoints if 0 < t < t_final]
    schedule = sorted(((float(t), dict(m)) for t, m in mode_schedule), key=lambda e: e[0])
    extra += [t for t, _ in schedule if 0 < t < t_final]
    grid = np.unique(np.round(np.concatenate([ticks, extra]), 12))

    wall0 = time.perf_counter()
    sim = Simulator(plant, params, options)
    sim.reset(0.0, x0, modes, input_vector(plant.input_names, signals, 0.0))
    pending = [e for e in schedule if e[0] <= 0.0]
    for _, m in pending:
        sim.command_modes(m, cause="schedule")
    schedule = [e for e in schedule if e[0] > 0.0]

    recorder = Recorder(sim)
    recorder.sample()
    for t_next in grid[1:]:
        sim.advance(float(t_next))
        while schedule and schedule[0][0] <= t_next + 1e-12:
            recorder.sample()
            sim.command_modes(schedule.pop(0)[1], cause="schedule")
        sim.set_inputs(input_vector(plant.input_names, signals, float(t_next)))
        recorder.sample()
    wall = time.perf_counter() - wall0
    result = recorder.result(wall)
    if not np.all(np.isfinite(result.values)):
        row, col = np.argwhere(~np.isfinite(result.values))[0]
        raise SimulationError(
            f"signal '{result.names[col]}' is not finite at t = {result.t[row]:.9g} s in mode "
            f"{result.modes[row]}"
        )
    return result
