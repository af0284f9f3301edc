"""Damping characteristics of any plant from exact linearizations (thesis §3.3).

A :class:`DampingCase` is a plant, an operating point, the disturbance inputs and the
outputs; :func:`damping_analysis` linearizes each case, forms the transfer functions
(zeros, poles, high-frequency gain, damping), normalises them by a rigid-inertia
reference ``G₀ = 1/(J₀ s)`` and validates the linear model against the nonlinear plant
(steps and sine sweeps, see :mod:`ptctrl.analysis.converter_validation`). The converter's
cases are in :mod:`ptctrl.analysis.converter_damping`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ptctrl.analysis.converter_validation import (
    StepCheck,
    SweepPoint,
    sine_sweep,
    step_check,
)
from ptctrl.errors import PtctrlError
from ptctrl.linearize.frequency import FrequencyResponse, Zpk, frequency_response, normalised, zpk
from ptctrl.linearize.linear_model import LinearModel, Mode
from ptctrl.linearize.linearize import linearize
from ptctrl.linearize.operating_point import OperatingPoint
from ptctrl.plant.plant import Plant
from ptctrl.sim.options import SolverOptions

#: Sine-sweep frequencies of the full report [Hz] (thesis: 0.5 to 100 Hz).
SWEEP_FREQUENCIES_HZ: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
#: Reduced set of the quick report and the tests [Hz].
QUICK_SWEEP_FREQUENCIES_HZ: tuple[float, ...] = (0.5, 5.0, 50.0)


# -- cases ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class DampingCase:
    """One operating point of one plant to analyse.

    Attributes
    ----------
    plant
        The nonlinear plant (hybrid variant for the validation runs).
    operating_point
        Steady state to linearize about (its modes are kept in the validation runs).
    inputs
        Disturbance input paths (e.g. shaft torques) [input units].
    outputs
        Response signal paths (e.g. shaft speeds).
    transfer_functions
        ``name -> (output, input)``; default every pair, named ``"output / input"``.
    step_outputs
        Signals compared in the step checks (default ``outputs``).
    sweep
        Name of the transfer function checked by the sine sweep (default the first);
        the sweep excites its input and measures every output.
    sweep_amplitude
        Sine amplitude [input unit].
    step_fraction
        Step size as a fraction of the operating value of each input (of the largest
        operating value among the inputs for an input at 0; of 1 if all are 0).
    point_fields
        ``short name -> signal path`` of the operating-point table (default: the mode
        states and inputs by path).
    reference
        Published values to print next to the trimmed ones, by ``point_fields`` name.
    reference_label
        Where ``reference`` comes from (e.g. ``"thesis Table 3.2"``).
    description
        One line for the report.
    labels
        Display names of signal paths in the report (e.g. ``{"pump_torque.tau": "τ_p"}``).
    """

    plant: Plant
    operating_point: OperatingPoint
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    transfer_functions: Mapping[str, tuple[str, str]] | None = None
    step_outputs: tuple[str, ...] | None = None
    sweep: str | None = None
    sweep_amplitude: float = 10.0
    step_fraction: float = 0.01
    point_fields: Mapping[str, str] | None = None
    reference: Mapping[str, float] | None = None
    reference_label: str = "reference"
    description: str = ""
    labels: Mapping[str, str] | None = None

    def label(self, path: str) -> str:
        """Display name of a signal path (the path itself by default)."""
        return (self.labels or {}).get(path, path)

    def channels(self) -> dict[str, tuple[str, str]]:
        """Transfer functions ``name -> (output, input)``."""
        if self.transfer_functions is not None:
            return dict(self.transfer_functions)
        return {f"{o} / {i}": (o, i) for i in self.inputs for o in self.outputs}

    def fields(self) -> dict[str, str]:
        """Operating-point table ``name -> signal path``."""
        if self.point_fields is not None:
            return dict(self.point_fields)
        op = self.operating_point
        return {n: n for n in (*op.x, *op.u)}

    def sweep_channel(self) -> str:
        """Name of the swept transfer function."""
        names = list(self.channels())
        name = self.sweep if self.sweep is not None else names[0]
        if name not in names:
            raise PtctrlError(f"sweep '{name}' is not a transfer function of the case: {names}")
        return name


CaseLike = DampingCase | tuple[Plant, OperatingPoint, Sequence[str], Sequence[str]]


def as_case(case: CaseLike) -> DampingCase:
    """A :class:`DampingCase` from itself or ``(plant, operating_point, inputs, outputs)``."""
    if isinstance(case, DampingCase):
        return case
    try:
        plant, op, inputs, outputs = case
    except (TypeError, ValueError):
        raise PtctrlError(
            "a damping case is a DampingCase or (plant, OperatingPoint, input_names, output_names)"
        ) from None
    return DampingCase(plant, op, tuple(inputs), tuple(outputs))


# -- results -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChannelResult:
    """One transfer function of a case.

    Attributes
    ----------
    name, output, input
        Name and channel (signal paths).
    raw
        ``G(s)`` in ZPK form (output unit per input unit, e.g. rad/s per N·m).
    normalised
        ``G/G₀`` (dimensionless; equal to ``raw`` without normalisation).
    response
        Frequency response of ``normalised`` over the analysis grid.
    """

    name: str
    output: str
    input: str
    raw: Zpk
    normalised: Zpk
    response: FrequencyResponse = field(repr=False)

    def modes(self) -> list[Mode]:
        """Natural frequency [rad/s] and damping ratio of each pole (one per pair)."""
        return _modes(self.normalised.poles)

    def low_frequency_gain(self) -> complex:
        """``G/G₀`` at ``s → 0`` (0 if it has a zero there, inf for a remaining pole)."""
        return complex(self.normalised(0.0))


def _modes(poles: np.ndarray) -> list[Mode]:
    out = []
    for lam in poles:
        if lam.imag < -1e-12 * max(1.0, abs(lam)):
            continue
        wn = float(abs(lam))
        out.append(Mode(complex(lam), wn, float(-lam.real / wn) if wn > 0 else float("nan")))
    return out


@dataclass(frozen=True)
class ModeAnalysis:
    """Everything computed for one case (one converter regime).

    Attributes
    ----------
    label
        Case name (``"multiplication"``).
    case
        The case.
    model
        Linear model (inputs ``case.inputs``, outputs ``case.outputs`` and
        ``case.step_outputs``).
    channels
        Transfer functions by name.
    steps
        Step checks, one per input (empty if not validated).
    sweep
        Sine-sweep points on the input of :attr:`sweep_channel` (empty if not validated).
    sweep_channel
        Name of the swept transfer function.
    """

    label: str
    case: DampingCase
    model: LinearModel = field(repr=False)
    channels: dict[str, ChannelResult]
    steps: tuple[StepCheck, ...] = ()
    sweep: tuple[SweepPoint, ...] = ()
    sweep_channel: str = ""

    @property
    def operating_point(self) -> OperatingPoint:
        return self.case.operating_point

    def poles(self) -> np.ndarray:
        """Eigenvalues of the linear model [1/s]."""
        return self.model.poles()

    def modes(self) -> list[Mode]:
        """Eigenvalues as natural frequency [rad/s] and damping ratio."""
        return self.model.modes()

    def point_values(self) -> dict[str, float]:
        """Operating point by the case's field names (SI units)."""
        return {k: float(self.operating_point[path]) for k, path in self.case.fields().items()}

    def sweep_measured_channels(self) -> dict[str, str]:
        """Output -> transfer-function name of every channel the sweep measures: those
        from the swept input to an output whose gain the sweep fitted."""
        if not self.sweep:
            return {}
        inp = self.sweep[0].input
        return {
            ch.output: name
            for name, ch in self.channels.items()
            if ch.input == inp and ch.output in self.sweep[0].nonlinear_gain
        }

    def sweep_rows(
        self, tolerance_db: float = 1.0, floor_db: float = -40.0, *, channel: str | None = None
    ) -> list[dict[str, Any]]:
        """Sweep check of one measured channel (default the swept one, :attr:`sweep_channel`):
        gains, difference, and whether it passes.

        A frequency is checked where the linear (normalised) gain is above ``floor_db``;
        it passes when the measured gain is within ``tolerance_db`` of the linear one.
        """
        if not self.sweep:
            return []
        out = self.channels[channel or self.sweep_channel].output
        rows = []
        for p in self.sweep:
            lin, nl = p.linear_gain_db(out), p.nonlinear_gain_db(out)
            checked = lin > floor_db
            rows.append(
                {
                    "frequency_hz": p.frequency_hz,
                    "linear_gain_db": lin,
                    "nonlinear_gain_db": nl,
                    "difference_db": nl - lin,
                    "checked": checked,
                    "passed": (abs(nl - lin) <= tolerance_db) if checked else None,
                    "mode_switches": len(p.events),
                }
            )
        return rows

    def to_json_dict(self) -> dict[str, Any]:
        """``{"operating_point", "poles", "transfer_functions", "sweep"}``."""
        return {
            "operating_point": self.point_values(),
            "poles": _pairs(self.poles()),
            "transfer_functions": {
                name: {
                    "zeros": _pairs(ch.normalised.zeros),
                    "poles": _pairs(ch.normalised.poles),
                    "gain": float(ch.normalised.gain),
                }
                for name, ch in self.channels.items()
            },
            "sweep": [
                {k: float(r[k]) for k in ("frequency_hz", "linear_gain_db", "nonlinear_gain_db")}
                for r in self.sweep_rows()
            ],
        }


def _pairs(values: np.ndarray) -> list[list[float]]:
    return [[float(np.real(v)), float(np.imag(v))] for v in np.asarray(values, complex)]


@dataclass(frozen=True)
class DampingAnalysis:
    """Damping analysis of several cases with one normalisation.

    Attributes
    ----------
    normalisation_inertia
        ``J₀`` [kg·m²] of ``G₀ = 1/(J₀ s)``; None if the transfer functions are not
        normalised.
    normalisation_label
        How ``J₀`` was chosen (``"I_p + I_s + I_t"``, ``"given"``).
    omega
        Frequency grid of the responses [rad/s].
    modes
        Results by case label.
    title
        Report title.
    notes
        Paragraphs for the report (e.g. why trimmed points differ from published ones).
    interpretation
        Paragraphs on what the gain diagrams mean for this plant.
    channel_notes
        Sentences on how the transfer functions are named (the converter's follow thesis
        Table 3.2), printed before the normalised form.
    sweep_notes
        Paragraphs on the sine sweeps (which input, what happened).
    """

    normalisation_inertia: float | None
    omega: np.ndarray = field(repr=False)
    modes: dict[str, ModeAnalysis] = field(default_factory=dict)
    normalisation_label: str = "given"
    title: str = "Damping analysis"
    notes: tuple[str, ...] = ()
    interpretation: tuple[str, ...] = ()
    sweep_notes: tuple[str, ...] = ()
    channel_notes: tuple[str, ...] = ()

    def to_json_dict(self) -> dict[str, Any]:
        """``{"normalisation_inertia": J0, "modes": {label: ModeAnalysis.to_json_dict()}}``."""
        return {
            "normalisation_inertia": (
                None if self.normalisation_inertia is None else float(self.normalisation_inertia)
            ),
            "modes": {label: m.to_json_dict() for label, m in self.modes.items()},
        }

    def max_step_error(self) -> float:
        """Largest step-check error over all cases, inputs and outputs [-]."""
        return max((s.max_error for m in self.modes.values() for s in m.steps), default=0.0)

    def max_sweep_difference_db(self, floor_db: float = -40.0) -> float:
        """Largest |measured − linear| gain over the checked sweep points of every measured
        channel (the rows of the report's sweep table, not only the swept channel) [dB]."""
        diffs = [
            abs(r["difference_db"])
            for m in self.modes.values()
            for name in m.sweep_measured_channels().values()
            for r in m.sweep_rows(floor_db=floor_db, channel=name)
            if r["checked"]
        ]
        return max(diffs, default=0.0)


# -- generic analysis ------------------------------------------------------------------------
def damping_analysis(
    cases: Mapping[str, CaseLike],
    *,
    J0: float | None,
    omega: np.ndarray | None = None,
    validate: bool = True,
    sweep_frequencies: Sequence[float] = QUICK_SWEEP_FREQUENCIES_HZ,
    normalisation_label: str = "given",
    title: str = "Damping analysis",
    notes: Sequence[str] = (),
    interpretation: Sequence[str] = (),
    sweep_notes: Sequence[str] = (),
    channel_notes: Sequence[str] = (),
    options: SolverOptions | None = None,
) -> DampingAnalysis:
    """Linearize, decompose and (optionally) validate every case.

    Parameters
    ----------
    cases
        ``{label: DampingCase}`` or ``{label: (plant, OperatingPoint, input_names,
        output_names)}``.
    J0
        Normalisation inertia [kg·m²] of ``G₀ = 1/(J₀ s)``; None for no normalisation
        (e.g. channels that are not torque → speed).
    omega
        Frequency grid [rad/s] (default ``logspace(-1, 3, 400)``).
    validate
        Run the step checks and the sine sweeps on the nonlinear plants.
    sweep_frequencies
        Sine-sweep frequencies [Hz].
    normalisation_label
        Text saying where ``J0`` came from.
    title, notes, interpretation, sweep_notes, channel_notes
        Texts for the report (see :class:`DampingAnalysis`).
    options
        Integrator settings of the validation runs.

    Returns
    -------
    DampingAnalysis
    """
    omega = np.logspace(-1, 3, 400) if omega is None else np.asarray(omega, dtype=float)
    results = {}
    for label, raw_case in cases.items():
        case = as_case(raw_case)
        results[label] = _analyse(
            label, case, J0, omega, validate, tuple(sweep_frequencies), options
        )
    return DampingAnalysis(
        normalisation_inertia=J0,
        omega=omega,
        modes=results,
        normalisation_label=normalisation_label,
        title=title,
        notes=tuple(notes),
        interpretation=tuple(interpretation),
        sweep_notes=tuple(sweep_notes),
        channel_notes=tuple(channel_notes),
    )


def _analyse(
    label: str,
    case: DampingCase,
    J0: float | None,
    omega: np.ndarray,
    validate: bool,
    frequencies: tuple[float, ...],
    options: SolverOptions | None,
) -> ModeAnalysis:
    channels = case.channels()
    step_outputs = tuple(case.step_outputs) if case.step_outputs is not None else case.outputs
    outputs = list(
        dict.fromkeys([*case.outputs, *(o for o, _ in channels.values()), *step_outputs])
    )
    inputs = list(dict.fromkeys([*case.inputs, *(i for _, i in channels.values())]))
    model = linearize(case.plant, case.operating_point, inputs=inputs, outputs=outputs)
    results = {}
    for name, (out, inp) in channels.items():
        g = zpk(model, out, inp)
        gn = normalised(g, J0) if J0 is not None else g
        fr = frequency_response(model, out, inp, omega, name=name)
        if J0 is not None:  # G/G0 = J0 jω G: exact on the grid, no cancellation needed
            fr = FrequencyResponse(
                fr.omega, fr.magnitude * J0 * fr.omega, fr.phase + np.pi / 2, out, inp, name
            )
        results[name] = ChannelResult(name, out, inp, g, gn, fr)
    steps: tuple[StepCheck, ...] = ()
    sweep: tuple[SweepPoint, ...] = ()
    swept = case.sweep_channel()
    if validate:
        op = case.operating_point
        typical = max((abs(op.u[i]) for i in case.inputs), default=0.0) or 1.0
        steps = tuple(
            step_check(
                case.plant,
                model,
                inp,
                step=case.step_fraction * (op.u[inp] if op.u[inp] != 0.0 else typical),
                outputs=step_outputs,
                options=options,
            )
            for inp in case.inputs
        )
        sweep_input = channels[swept][1]
        sweep_outputs = [o for o in case.outputs if o in model.output_names]
        if channels[swept][0] not in sweep_outputs:
            sweep_outputs.append(channels[swept][0])
        sweep = sine_sweep(
            case.plant,
            model,
            sweep_input,
            frequencies,
            amplitude=case.sweep_amplitude,
            outputs=sweep_outputs,
            J0=J0,
            options=options,
        )
    return ModeAnalysis(label, case, model, results, steps, sweep, swept)
