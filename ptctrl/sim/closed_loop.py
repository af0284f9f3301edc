"""Closed-loop simulation: any controller, sampled with a zero-order hold.

A controller is any object with the :class:`Controller` protocol: it names the signals it
measures, and every sample period ``step(t, y)`` returns an :class:`Action` — input values
to hold until the next sample and commanded modes (a gear, a lock-up clutch). Rule-based
drivers, shift schedules and MPC controllers all fit.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ptctrl.errors import SimulationError
from ptctrl.plant.plant import Plant
from ptctrl.progress import Progress, check_interrupt
from ptctrl.sim.inputs import SignalLike, as_signal
from ptctrl.sim.options import SolverOptions
from ptctrl.sim.recorder import Recorder
from ptctrl.sim.result import SimulationResult
from ptctrl.sim.simulator import Simulator

__all__ = ["Action", "ClosedLoopResult", "Controller", "Sensing", "simulate_closed_loop"]


@dataclass(frozen=True)
class Action:
    """What a controller applies until its next sample.

    Attributes
    ----------
    inputs
        Plant input values by path (held, zero-order).
    modes
        Commanded mode values by path (e.g. ``{"gearbox.gear": "2"}``).
    info
        Anything the controller wants logged (predictions, solver status, ...).
    """

    inputs: Mapping[str, float] = field(default_factory=dict)
    modes: Mapping[str, str] = field(default_factory=dict)
    info: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """Protocol of everything :func:`simulate_closed_loop` can drive a plant with."""

    @property
    def measurements(self) -> Sequence[str]:
        """Signal paths the controller reads."""
        ...

    def reset(self, t0: float) -> None:
        """Prepare for a run starting at ``t0``."""
        ...

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        """Decide the action at sample time ``t`` from the measurements ``y``."""
        ...


@runtime_checkable
class Sensing(Protocol):
    """Protocol of a sensor layer between plant and controller
    (:class:`ptctrl.sensors.SensorSet` is one): it samples true plant signals every
    :attr:`base_dt` and tells what the control unit reads."""

    @property
    def signals(self) -> Sequence[str]:
        """True plant signals sampled."""
        ...

    @property
    def provides(self) -> Sequence[str]:
        """Signal paths a controller can read from it."""
        ...

    @property
    def base_dt(self) -> float:
        """Interval [s] at which the plant is sampled (must divide the controller's)."""
        ...

    def reset(self, t0: float) -> None:
        """Forget the past (start of a run)."""
        ...

    def sample(self, t: float, values: Mapping[str, float]) -> None:
        """Take the true ``values`` (by path) at time ``t`` [s]."""
        ...

    def read(self, t: float) -> dict[str, float]:
        """What the controller reads at ``t`` [s], by path."""
        ...


@dataclass(frozen=True)
class ClosedLoopResult:
    """A closed-loop run: the plant trajectory and the controller's log.

    Attributes
    ----------
    result
        Plant signals at every sample (after the action was applied).
    actions
        The action of every sample.
    step_time_s
        Wall time of every ``controller.step`` call [s].
    step_cpu_s
        CPU time of the process over every ``controller.step`` call [s]
        (:func:`time.process_time`): on a loaded machine the wall time grows with the
        other processes' load, the CPU time does not (a multi-threaded solver may take
        more CPU than wall time). Empty for a result built without it.
    feedback
        What the controller read: ``"truth"`` (the plant's signals) or ``"sensors"``
        (a :class:`Sensing` layer's readings).
    """

    result: SimulationResult
    actions: tuple[Action, ...]
    step_time_s: np.ndarray
    step_cpu_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    feedback: str = "truth"

    def __getitem__(self, name: str) -> np.ndarray:
        return self.result[name]

    @property
    def t(self) -> np.ndarray:
        return self.result.t


def simulate_closed_loop(
    plant: Plant,
    controller: Controller,
    t_final: float,
    *,
    params: Mapping[str, float] | None = None,
    dt: float = 0.05,
    inputs: Mapping[str, SignalLike] | None = None,
    x0: Mapping[str, float] | None = None,
    modes: Mapping[str, str] | None = None,
    options: SolverOptions | None = None,
    progress: Callable[[float], object] | None = None,
    record_dt: float | None = None,
    sensors: Sensing | None = None,
) -> ClosedLoopResult:
    """Run ``plant`` under ``controller`` sampled every ``dt`` seconds.

    Parameters
    ----------
    plant
        Assembled plant.
    controller
        Any object following :class:`Controller`.
    t_final
        End time [s].
    params
        Plant parameter values by path.
    dt
        Sample period [s]; actions are held (zero-order) in between.
    inputs
        Exogenous inputs the controller does not set (road grade, wind, ...): constants,
        callables of time or ``(times, values)`` tables, sampled every ``dt``.
    x0, modes
        Initial state (full-state names) and modes.
    options
        Integrator settings.
    progress
        Called with the simulated time [s] about once per simulated second (progress bars);
        default: a :class:`~ptctrl.progress.Progress` on stderr (silent for short runs,
        under ``ptctrl.progress.set_quiet(True)`` and inside another one's run).
    record_dt
        Output interval [s] if finer than ``dt`` (e.g. to resolve the crank-angle
        engine's torque pulsation with a 10 Hz controller); it must divide ``dt``.
    sensors
        A :class:`Sensing` layer: the controller reads its readings instead of the
        plant's signals (it must provide every signal the controller measures); the
        integrator stops every ``sensors.base_dt`` (which must divide ``dt``) to sample
        the plant for it. ``None`` (default): the controller reads the plant's signals.

    Raises
    ------
    SimulationError
        If an input is set by nobody, or on integration failure.
    """
    sub_steps = 1
    if record_dt is not None:
        sub_steps = round(dt / record_dt) if record_dt > 0 else 0
        if sub_steps < 1 or abs(sub_steps * record_dt - dt) > 1e-9 * dt:
            raise SimulationError(f"record_dt = {record_dt!r} s must divide dt = {dt!r} s")
    sense_steps = 0
    if sensors is not None:
        base = float(sensors.base_dt)
        sense_steps = round(dt / base) if base > 0 else 0
        if sense_steps < 1 or abs(sense_steps * base - dt) > 1e-9 * dt:
            raise SimulationError(f"sensor base period {base!r} s must divide dt = {dt!r} s")
    exogenous = {n: as_signal(n, v) for n, v in (inputs or {}).items()}
    unknown = sorted(set(exogenous) - set(plant.input_names))
    if unknown:
        raise SimulationError(f"unknown inputs {unknown}")
    sim = Simulator(plant, params, options)
    index = {n: i for i, n in enumerate(plant.input_names)}
    wall0 = time.perf_counter()
    sim.reset(0.0, x0, modes)
    controller.reset(0.0)
    measured = tuple(controller.measurements)
    missing = [n for n in measured if n not in sim.tools().dae.signal_names]
    if missing and sensors is None:
        raise SimulationError(f"controller measures unknown signals {missing}")
    sensed: tuple[str, ...] = ()
    if sensors is not None:
        sensors.reset(0.0)
        sensed = tuple(sensors.signals)
        unknown_sensed = [n for n in sensed if n not in sim.tools().dae.signal_names]
        if unknown_sensed:
            raise SimulationError(f"sensors sample unknown plant signals {unknown_sensed}")
        unprovided = [n for n in measured if n not in set(sensors.provides)]
        if unprovided:
            raise SimulationError(
                f"controller reads {unprovided}, which no sensor provides (wrap it in an "
                "estimator: ptctrl.mpc.sensor_feedback.SensorFeedback)"
            )

    def sense(t_s: float) -> None:
        assert sensors is not None
        sensors.sample(t_s, dict(zip(sensed, map(float, sim.measure(sensed)), strict=True)))

    set_by_controller: set[str] = set()

    recorder = Recorder(sim)
    actions: list[Action] = []
    step_times: list[float] = []
    step_cpu: list[float] = []
    n_steps = int(np.ceil(t_final / dt - 1e-9))
    bar = Progress(t_final, "simulating", unit="s") if progress is None else None
    for k in range(n_steps + 1):
        t = min(k * dt, t_final)
        if sensors is None:
            y = dict(zip(measured, map(float, sim.measure(measured)), strict=True))
        else:
            sense(t)
            reading = sensors.read(t)
            y = {n: reading[n] for n in measured}
        c0, p0 = time.perf_counter(), time.process_time()
        action = controller.step(t, y)
        step_cpu.append(time.process_time() - p0)
        step_times.append(time.perf_counter() - c0)
        check_interrupt()  # a Ctrl-C that the controller's solver caught
        actions.append(action)
        if action.modes:
            sim.command_modes(action.modes, cause="controller")
        u = sim.u.copy()
        for name, sig in exogenous.items():
            u[index[name]] = sig(t)
        for name, value in action.inputs.items():
            if name not in index:
                raise SimulationError(f"controller sets unknown input '{name}' at t = {t:g} s")
            u[index[name]] = float(value)
            set_by_controller.add(name)
        if k == 0:
            unset = [
                n for n in plant.input_names if n not in exogenous and n not in set_by_controller
            ]
            if unset:
                raise SimulationError(
                    f"inputs {unset} are set neither by the controller nor as exogenous inputs"
                )
        sim.set_inputs(u)
        recorder.sample()
        if k < n_steps:
            t_next = min((k + 1) * dt, t_final)
            if sensors is None:
                for j in range(1, sub_steps):
                    t_rec = t + j * dt / sub_steps
                    if t_rec >= t_next - 1e-12:
                        break
                    sim.advance(t_rec)
                    recorder.sample()
            else:
                # stops of the recorder and of the sensors, in time order
                stops: dict[int, list[bool]] = {}
                for j in range(1, sub_steps):
                    stops.setdefault(round(j * 1e9 / sub_steps), [False, False])[0] = True
                for j in range(1, sense_steps):
                    stops.setdefault(round(j * 1e9 / sense_steps), [False, False])[1] = True
                for key in sorted(stops):
                    t_sub = t + key * 1e-9 * dt
                    if t_sub >= t_next - 1e-12:
                        break
                    sim.advance(t_sub)
                    if stops[key][0]:
                        recorder.sample()
                    if stops[key][1]:
                        sense(t_sub)
            sim.advance(t_next)
            if bar is not None:
                bar.update(sim.t)  # rate-limited, and checks for Ctrl-C
            elif progress is not None and int(sim.t) != int(t):
                progress(sim.t)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall0
    result = recorder.result(wall)
    return ClosedLoopResult(
        result,
        tuple(actions),
        np.array(step_times),
        np.array(step_cpu),
        "truth" if sensors is None else "sensors",
    )
