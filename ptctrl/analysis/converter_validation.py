"""Validation of a linear model against its nonlinear (hybrid) plant: steps and sine sweeps.

Both checks start the nonlinear plant at the operating point the model was linearized
about, in the same modes, and compare deviations from it.

* :func:`step_check`: a small step (default 1 % of the operating value) on one input;
  the nonlinear response from :func:`~ptctrl.sim.simulate` against the linear one from
  ``control.forced_response``. The error of an output is ``max_t |Δy_nl − Δy_lin|``
  relative to the step-response amplitude ``max_t |Δy_lin|``.
* :func:`sine_sweep`: ``u = u_e + a sin(2π f t)`` on one input at each frequency; the
  amplitude ratio of the steady-state sinusoid of an output against ``|G(j2πf)|``.

Step-check error
----------------
The error is normalised per output by that output's own linear step-response amplitude
(its final change for the settling responses here). For an exact linearization it is
second order: proportional to the step, independent of its sign, and for a plant that
settles it equals ``½ |y''| δ / |y'|`` of the static map ``u -> y_ss(u)`` (checked against
exact trims in the tests). An output whose first-order response nearly cancels therefore
shows a large *relative* error although the model is no more curved there. The Hrovat–Tobler
converter is an example: its equations are homogeneous of degree 2 in ``(w, Q)``, so
``Q_ss = w_p φ(SR)``; a pump-torque step in torque multiplication raises ``w_p`` and the
speed ratio, whose effects on ``Q`` almost cancel (``ΔQ/Q`` is 13× smaller than their sum),
and a 1 % step gives 3.1 % on ``Q`` against ≤ 2 % on the speeds. The relative errors of a
1 % step depend only on the speed ratio (homogeneity); in multiplication the ``Q`` error
falls from 7 % near stall to below 2 % above SR ≈ 0.65, so the thesis's operating point
(SR 0.57) is not unusual.

A plant with a pole at 0 (a free stator between two torque sources) does not settle: a
one-sided torque step accelerates it along a ramp, the state leaves the neighbourhood of
the operating point, and the relative error grows with ``t_final`` (default
:func:`step_horizon`, five time constants of the slowest decaying pole); the error
reported is that window's.

Sine-sweep method
-----------------
The input is applied as a callable sampled by the simulator every ``dt = 1/(n f)``
(``n = samples_per_period`` ≥ 40) and held (zero-order hold). It is sampled at mid-step,
``u_k = u_e + a sin(ω (t_k + dt/2))``, which cancels the hold's half-sample delay; the held
staircase then has the fundamental ``a sinc(ω dt/2) sin(ωt)`` (−0.009 dB at n = 40), and
that amplitude is the reference of the measured ratio.

The plant starts on the *linear* periodic solution ``x_e + a Im[(jωI − A)⁻¹ b]`` rather
than at rest, so the start-up transient is only the (second-order) nonlinear mismatch and
one settling period suffices even for slow poles; the steady-state sinusoid is then fitted
by linear least squares on the last ``fit_periods`` periods with the basis
``[1, t, cos ωt, sin ωt]`` — the constant and trend absorb what is left of the transient
and any drift of a free rigid-body mode (a converter with a free stator integrates the
net torque: its speeds have no restoring force). Starting on the periodic solution also
removes the mean offset that a sine started at rest would give such an integrator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.linearize.linear_model import LinearModel
from ptctrl.linearize.operating_point import OperatingPoint
from ptctrl.plant.plant import Plant
from ptctrl.sim import simulate
from ptctrl.sim.options import Event, SolverOptions

__all__ = [
    "StepCheck",
    "SweepPoint",
    "full_state",
    "sine_sweep",
    "sine_sweep_point",
    "step_check",
    "step_horizon",
]


@dataclass(frozen=True)
class StepCheck:
    """Linear vs nonlinear response to a step on one input.

    Attributes
    ----------
    input
        Stepped input path.
    step
        Step size (input unit, e.g. N·m).
    t
        Sample times [s].
    linear, nonlinear
        Output deviations from the operating point by path (output units).
    error
        ``max |Δy_nl − Δy_lin| / max |Δy_lin|`` per output [-].
    events
        Mode switches of the nonlinear run (empty if it stayed in the linearized modes).
    """

    input: str
    step: float
    t: np.ndarray = field(repr=False)
    linear: dict[str, np.ndarray] = field(repr=False)
    nonlinear: dict[str, np.ndarray] = field(repr=False)
    error: dict[str, float]
    events: tuple[Event, ...] = ()

    @property
    def max_error(self) -> float:
        """Largest relative error over the outputs [-]."""
        return max(self.error.values(), default=0.0)


@dataclass(frozen=True)
class SweepPoint:
    """Measured steady-state sinusoid of a nonlinear run at one frequency.

    Attributes
    ----------
    frequency_hz
        Excitation frequency [Hz].
    input
        Excited input path.
    amplitude
        Fundamental amplitude of the applied (held) input (input unit).
    linear_gain, nonlinear_gain
        ``|G(jω)|`` and measured amplitude ratio per output path (output unit per input
        unit).
    linear_phase, nonlinear_phase
        Phases [rad] per output.
    normalisation
        Factor the gains are multiplied by for the ``*_db`` values (``J₀ ω`` for
        ``G/G₀``, 1 without normalisation).
    t, traces
        Sample times [s] and output deviations (output units) of the run, for plots.
    fit_residual
        RMS of the least-squares fit residual per output, relative to the amplitude [-].
    events
        Mode switches during the run.
    """

    frequency_hz: float
    input: str
    amplitude: float
    linear_gain: dict[str, float]
    nonlinear_gain: dict[str, float]
    linear_phase: dict[str, float]
    nonlinear_phase: dict[str, float]
    normalisation: float
    t: np.ndarray = field(repr=False)
    traces: dict[str, np.ndarray] = field(repr=False)
    fit_residual: dict[str, float] = field(default_factory=dict)
    events: tuple[Event, ...] = ()

    def linear_gain_db(self, output: str) -> float:
        """Linear gain of ``output`` (normalised if so configured) [dB]."""
        return float(20 * np.log10(self.linear_gain[output] * self.normalisation))

    def nonlinear_gain_db(self, output: str) -> float:
        """Measured gain of ``output`` (normalised if so configured) [dB]."""
        return float(20 * np.log10(self.nonlinear_gain[output] * self.normalisation))

    def difference_db(self, output: str) -> float:
        """Measured minus linear gain [dB]."""
        return self.nonlinear_gain_db(output) - self.linear_gain_db(output)


def full_state(plant: Plant, op: OperatingPoint, dx: np.ndarray | None = None) -> dict[str, float]:
    """Full-state initial values (for ``simulate(x0=...)``) of ``op`` plus a deviation.

    Parameters
    ----------
    plant
        The plant of ``op``.
    op
        Operating point.
    dx
        Deviation of the mode states (``op.x`` order), default none.
    """
    dae = plant.dae(op.modes)
    x = op.x_vector if dx is None else op.x_vector + np.asarray(dx, dtype=float)
    return plant.state_dict(np.array(dae.expand(x, op.p), dtype=float).ravel())


def _params(op: OperatingPoint) -> dict[str, float]:
    return dict(zip(op.p_names, map(float, op.p), strict=True))


def _model_for(model: LinearModel, outputs: Sequence[str]) -> LinearModel:
    missing = [o for o in outputs if o not in model.output_names]
    if missing:
        raise PtctrlError(
            f"outputs {missing} are not outputs of the linear model {list(model.output_names)}"
        )
    return model.select(outputs=list(outputs))


def step_horizon(model: LinearModel, settle: float = 5.0, cap: float = 10.0) -> float:
    """``settle`` time constants of the slowest decaying pole (poles at 0 ignored) [s]."""
    poles = model.poles()
    scale = max(1.0, float(np.max(np.abs(poles), initial=0.0)))
    decaying = -poles.real[poles.real < -1e-9 * scale]
    if decaying.size == 0:
        return cap
    return float(min(cap, settle / np.min(decaying)))


def step_check(
    plant: Plant,
    model: LinearModel,
    input: str,
    *,
    fraction: float = 0.01,
    step: float | None = None,
    outputs: Sequence[str] | None = None,
    t_final: float | None = None,
    samples: int = 200,
    options: SolverOptions | None = None,
) -> StepCheck:
    """Step on ``input`` from the model's operating point, nonlinear vs linear.

    Parameters
    ----------
    plant
        The nonlinear plant the model was linearized from.
    model
        Linear model with its operating point.
    input
        Input path to step.
    fraction
        Step as a fraction of the operating value of the input (used when ``step`` is
        None; an input at 0 needs ``step``).
    step
        Step size (input unit).
    outputs
        Outputs to compare (default all model outputs).
    t_final
        Horizon [s] (default :func:`step_horizon`).
    samples
        Output samples over the horizon.
    options
        Integrator settings of the nonlinear run.

    Returns
    -------
    StepCheck
    """
    op = _operating_point(model)
    u_e = op.u[input]
    if step is None:
        step = fraction * u_e
        if step == 0.0:
            raise PtctrlError(f"input '{input}' is 0 at the operating point: give step=")
    outs = list(outputs) if outputs is not None else list(model.output_names)
    sub = _model_for(model, outs).select(inputs=[input])
    horizon = step_horizon(model) if t_final is None else float(t_final)
    dt = horizon / samples
    inputs = {name: float(op.u[name]) for name in plant.input_names}
    inputs[input] = u_e + step
    res = simulate(
        plant,
        _params(op),
        inputs,
        samples * dt,
        x0=full_state(plant, op),
        modes=op.modes,
        dt=dt,
        options=options,
    )
    t = res.t
    lin = ct.forced_response(sub.to_ss(), t, np.full((1, t.size), step))
    y_lin = np.atleast_2d(lin.outputs)
    linear = {o: y_lin[i] for i, o in enumerate(outs)}
    nonlinear = {o: res[o] - op[o] for o in outs}
    error = {}
    for o in outs:
        amp = float(np.max(np.abs(linear[o])))
        error[o] = float(np.max(np.abs(nonlinear[o] - linear[o]))) / amp if amp > 0 else np.inf
    return StepCheck(input, float(step), t, linear, nonlinear, error, tuple(res.events))


def _operating_point(model: LinearModel) -> OperatingPoint:
    if model.operating_point is None:
        raise PtctrlError("the linear model carries no operating point")
    return model.operating_point


def sine_sweep_point(
    plant: Plant,
    model: LinearModel,
    input: str,
    frequency_hz: float,
    *,
    amplitude: float = 10.0,
    outputs: Sequence[str] | None = None,
    samples_per_period: int = 40,
    settle_periods: int = 1,
    fit_periods: int = 2,
    normalisation: float = 1.0,
    options: SolverOptions | None = None,
) -> SweepPoint:
    """Nonlinear response to ``u = u_e + amplitude · sin(2πft)`` on ``input``.

    Parameters
    ----------
    plant, model
        Nonlinear plant and its linear model (with operating point).
    input
        Excited input path.
    frequency_hz
        Excitation frequency [Hz].
    amplitude
        Sine amplitude (input unit), e.g. 10 N·m as in thesis Figs 3.32–3.34.
    outputs
        Outputs to measure (default all model outputs).
    samples_per_period
        Input-hold samples per period (≥ 40, so ``dt ≤ T/40``).
    settle_periods, fit_periods
        Periods simulated before the fit window, and periods fitted.
    normalisation
        Factor applied to both gains for the dB values: ``J₀ · 2πf`` compares ``G/G₀``
        with ``G₀ = 1/(J₀ s)``; 1 compares ``G`` itself.
    options
        Integrator settings.

    Returns
    -------
    SweepPoint
        See the module docstring for the method.
    """
    if samples_per_period < 40:
        raise PtctrlError("samples_per_period must be at least 40 (dt <= period/40)")
    if not (frequency_hz > 0 and np.isfinite(frequency_hz)):
        raise PtctrlError(f"frequency must be positive, got {frequency_hz}")
    op = _operating_point(model)
    outs = list(outputs) if outputs is not None else list(model.output_names)
    sub = _model_for(model, outs)
    j = sub.input_names.index(input)
    w = 2.0 * np.pi * frequency_hz
    dt = 1.0 / (frequency_hz * samples_per_period)
    a_eff = amplitude * float(np.sinc(1.0 / samples_per_period))  # sinc(ω dt / 2)
    n = sub.A.shape[0]
    X = np.linalg.solve(1j * w * np.eye(n) - sub.A, sub.B[:, j])  # state phasor per unit input
    G = sub.C @ X + sub.D[:, j]
    dx0 = a_eff * np.imag(X)

    u_e = float(op.u[input])
    inputs: dict[str, object] = {name: float(op.u[name]) for name in plant.input_names}
    inputs[input] = lambda t: u_e + amplitude * np.sin(w * (t + 0.5 * dt))
    periods = settle_periods + fit_periods
    res = simulate(
        plant,
        _params(op),
        inputs,  # type: ignore[arg-type]
        periods * samples_per_period * dt,
        x0=full_state(plant, op, dx0),
        modes=op.modes,
        dt=dt,
        options=options,
    )
    t = res.t
    window = t >= settle_periods / frequency_hz - 0.25 * dt
    tw = t[window]
    basis = np.column_stack([np.ones_like(tw), tw - tw.mean(), np.cos(w * tw), np.sin(w * tw)])
    gains, phases, resid, traces = {}, {}, {}, {}
    for o in outs:
        y = res[o] - op[o]
        traces[o] = y
        coef, *_ = np.linalg.lstsq(basis, y[window], rcond=None)
        amp = float(np.hypot(coef[2], coef[3]))
        gains[o] = amp / a_eff
        phases[o] = float(np.arctan2(coef[2], coef[3]))  # y ≈ amp sin(ωt + φ)
        fit = basis @ coef
        rms = float(np.sqrt(np.mean((y[window] - fit) ** 2)))
        resid[o] = rms / amp if amp > 0 else np.inf
    return SweepPoint(
        frequency_hz=float(frequency_hz),
        input=input,
        amplitude=a_eff,
        linear_gain={o: float(abs(G[i])) for i, o in enumerate(outs)},
        nonlinear_gain=gains,
        linear_phase={o: float(np.angle(G[i])) for i, o in enumerate(outs)},
        nonlinear_phase=phases,
        normalisation=float(normalisation),
        t=t,
        traces=traces,
        fit_residual=resid,
        events=tuple(res.events),
    )


def sine_sweep(
    plant: Plant,
    model: LinearModel,
    input: str,
    frequencies_hz: Sequence[float],
    *,
    amplitude: float = 10.0,
    outputs: Sequence[str] | None = None,
    J0: float | None = None,
    samples_per_period: int = 40,
    settle_periods: int = 1,
    fit_periods: int = 2,
    options: SolverOptions | None = None,
) -> tuple[SweepPoint, ...]:
    """:func:`sine_sweep_point` at each frequency.

    Parameters
    ----------
    plant, model, input, amplitude, outputs, samples_per_period, settle_periods, fit_periods
        As :func:`sine_sweep_point`.
    options
        As :func:`sine_sweep_point`.
    frequencies_hz
        Excitation frequencies [Hz].
    J0
        If given, the dB values are of ``G/G₀`` with ``G₀ = 1/(J₀ s)`` (gain × ``J₀ ω``),
        as the normalised transfer functions; ``J0`` in kg·m².
    """
    return tuple(
        sine_sweep_point(
            plant,
            model,
            input,
            f,
            amplitude=amplitude,
            outputs=outputs,
            samples_per_period=samples_per_period,
            settle_periods=settle_periods,
            fit_periods=fit_periods,
            normalisation=(J0 * 2 * np.pi * f) if J0 is not None else 1.0,
            options=options,
        )
        for f in frequencies_hz
    )
