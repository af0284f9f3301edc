"""Damping characteristics from exact linearizations (thesis §3.3, Table 3.2, Figs 3.25–3.34).

The generic part works for any plant: a :class:`DampingCase` is a plant, an operating
point, the disturbance inputs and the outputs; :func:`damping_analysis` linearizes each
case, forms the transfer functions (zeros, poles, high-frequency gain, damping),
normalises them by a rigid-inertia reference ``G₀ = 1/(J₀ s)`` and validates the linear
model against the nonlinear plant (steps and sine sweeps, see
:mod:`ptctrl.analysis.converter_validation`). The converter part defines the thesis's
three operating points and runs the analysis on the converter between two torque sources
(:func:`converter_damping`).

Transfer-function names (converter)
-----------------------------------
The thesis writes that the converter "damps the high frequency disturbances transferred
from the pump to turbine side (G_pt), and vice versa (G_tp)". The first index is therefore
the side where the disturbance torque enters and the second the side whose speed
responds (``G_from,to``), which is the reverse of the usual ``G_output,input``:

========  ======================  =========================
name      channel                 meaning
========  ======================  =========================
``Gpp``   ``w_p / τ_p``           pump torque → pump speed
``Gpt``   ``w_t / τ_p``           pump torque → turbine speed
``Gtp``   ``w_p / τ_t``           turbine torque → pump speed
``Gtt``   ``w_t / τ_t``           turbine torque → turbine speed
========  ======================  =========================

Normalisation
-------------
``G/G₀ = J₀ s G(s)`` compares the speed response to that of a converter-less driveline, a
rigid inertia ``J₀``; |G/G₀| < 0 dB means the disturbance is damped relative to it.
The thesis text uses ``J₀ = I_p + I_s + I_t`` (the default here); the notes observe that
the published gains fit ``I_p + I_t`` — pass ``J0="I_p+I_t"`` (or a number) for that. With
a free stator the converter's total angular momentum integrates the net torque, so every
``G`` has a pole at ``s = 0``; ``J₀ s`` cancels it (explicit ZPK cancellation), leaving a
finite low-frequency gain.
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
from ptctrl.errors import OperatingPointError, PtctrlError
from ptctrl.linearize.frequency import FrequencyResponse, Zpk, frequency_response, normalised, zpk
from ptctrl.linearize.linear_model import LinearModel, Mode
from ptctrl.linearize.linearize import linearize
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem
from ptctrl.plant.converter.benches import (
    PUMP_TORQUE,
    TURBINE_TORQUE,
    converter_between_torque_sources,
)
from ptctrl.plant.plant import Plant
from ptctrl.sim.simulator import SolverOptions

__all__ = [
    "CONVERTER_INTERPRETATION",
    "CONVERTER_LABELS",
    "CONVERTER_MODES",
    "CONVERTER_POINT_FIELDS",
    "CONVERTER_SWEEP_NOTE",
    "CONVERTER_TRANSFER_FUNCTIONS",
    "QUICK_SWEEP_FREQUENCIES_HZ",
    "SWEEP_FREQUENCIES_HZ",
    "THESIS_TABLE_3_2",
    "ChannelResult",
    "DampingAnalysis",
    "DampingCase",
    "ModeAnalysis",
    "as_case",
    "converter_cases",
    "converter_damping",
    "converter_operating_points",
    "damping_analysis",
    "normalisation_inertia",
    "table_3_2_notes",
]

#: The three operating regimes of thesis §3.3 / Table 3.2.
CONVERTER_MODES = ("multiplication", "coupling", "reverse")

W_P, W_T, W_S, Q = "converter.w_p", "converter.w_t", "converter.w_s", "converter.Q"

#: Converter transfer functions, name -> (output, input); see the module docstring.
CONVERTER_TRANSFER_FUNCTIONS: dict[str, tuple[str, str]] = {
    "Gpp": (W_P, PUMP_TORQUE),
    "Gpt": (W_T, PUMP_TORQUE),
    "Gtp": (W_P, TURBINE_TORQUE),
    "Gtt": (W_T, TURBINE_TORQUE),
}

#: Operating-point fields of the JSON output -> signal path.
CONVERTER_POINT_FIELDS: dict[str, str] = {
    "w_p": W_P,
    "w_t": W_T,
    "w_s": W_S,
    "Q": Q,
    "tau_p": PUMP_TORQUE,
    "tau_t": TURBINE_TORQUE,
}

#: Display names of the converter signals.
CONVERTER_LABELS: dict[str, str] = {
    W_P: "w_p",
    W_T: "w_t",
    W_S: "w_s",
    Q: "Q",
    PUMP_TORQUE: "τ_p",
    TURBINE_TORQUE: "τ_t",
}

#: Thesis Table 3.2 equilibrium points (as printed), by regime.
THESIS_TABLE_3_2: dict[str, dict[str, float]] = {
    "multiplication": {"tau_p": 100.0, "tau_t": -150.0, "w_p": 207.0, "w_t": 207.0},
    "coupling": {"tau_p": 150.0, "tau_t": -150.0, "w_p": 223.0, "w_t": 205.0},
    "reverse": {"tau_p": -150.0, "tau_t": 150.0, "w_p": 165.0, "w_t": 376.0},
}

#: Sine-sweep frequencies of the full report [Hz] (thesis: 0.5 to 100 Hz).
SWEEP_FREQUENCIES_HZ: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
#: Reduced set of the quick report and the tests [Hz].
QUICK_SWEEP_FREQUENCIES_HZ: tuple[float, ...] = (0.5, 5.0, 50.0)

CONVERTER_INTERPRETATION = (
    "For the converter the reference is a converter-less driveline: pump, stator and turbine "
    "as one rigid inertia J₀. The cross channels Gpt (pump torque → turbine speed) and Gtp "
    "(turbine torque → pump speed) fall off with frequency: the fluid coupling is a low-pass "
    "filter from the pump side to the turbine side and back, and damps high-frequency "
    "disturbances far better than a rigid driveline. The direct channels Gpp and Gtt tend at "
    "high frequency to J₀/I_p (+3 dB) and J₀/I_t (+14 dB): the shaft that is hit has only "
    "its own inertia, so there the converter damps worse than the converter-less driveline "
    "(the thesis's conclusion). With the stator locked the converter is stable between two "
    "torque sources, so every G/G₀ vanishes at low frequency; with a free stator the total "
    "angular momentum integrates the net torque like G₀ does, so G/G₀ tends to a finite "
    "value."
)

CONVERTER_SWEEP_NOTE = (
    "Converter: τ = τ_e + 10 sin(2πft) N·m on the pump in the forward modes and on the "
    "turbine in reverse flow (thesis Figs 3.32–3.34), 0.5–100 Hz. In the coupling mode at "
    "0.5 and 1 Hz the linear model predicts a stator speed swing larger than its operating "
    "11.4 rad/s, so the one-way clutch locks for part of each period in the nonlinear run "
    "(counted as mode switches); the fundamental still agrees within a few tenths of a dB."
)

# Table 3.1 defaults and the reference trims, used to scale the initial guesses
_REF = {"rho": 840.0, "r_p": 0.11, "A": 0.0097}
_GUESS = {
    "multiplication": {W_P: 226.894, W_T: 128.355, Q: 0.061839},
    "coupling": {W_S: 11.420, Q: 0.034619, PUMP_TORQUE: 63.917, TURBINE_TORQUE: -63.917},
    "reverse": {W_S: 136.364, Q: -0.072621, PUMP_TORQUE: -241.30, TURBINE_TORQUE: 241.30},
}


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

    def sweep_rows(
        self, tolerance_db: float = 1.0, floor_db: float = -40.0
    ) -> list[dict[str, Any]]:
        """Sweep check of the swept channel: gains, difference, and whether it passes.

        A frequency is checked where the linear (normalised) gain is above ``floor_db``;
        it passes when the measured gain is within ``tolerance_db`` of the linear one.
        """
        if not self.sweep:
            return []
        out = self.channels[self.sweep_channel].output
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
        """Largest |measured − linear| gain over the checked sweep points [dB]."""
        diffs = [
            abs(r["difference_db"])
            for m in self.modes.values()
            for r in m.sweep_rows(floor_db=floor_db)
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
    title, notes, interpretation, sweep_notes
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


# -- the converter ---------------------------------------------------------------------------
def _values(plant: Plant, params: Mapping[str, float] | None) -> dict[str, float]:
    return dict(zip(plant.parameter_names, map(float, plant.parameter_vector(params)), strict=True))


def normalisation_inertia(
    J0: float | str | None, params: Mapping[str, float] | None = None
) -> tuple[float, str]:
    """``J₀`` [kg·m²] and its label from a number or ``"I_p+I_s+I_t"`` / ``"I_p+I_t"``.

    ``None`` means the thesis text's ``I_p + I_s + I_t``.
    """
    if J0 is None or isinstance(J0, str):
        plant = converter_between_torque_sources(variant="hybrid")
        v = _values(plant, params)
        key = (J0 or "I_p+I_s+I_t").replace(" ", "")
        sums = {
            "I_p+I_s+I_t": ("converter.I_p", "converter.I_s", "converter.I_t"),
            "I_p+I_t": ("converter.I_p", "converter.I_t"),
        }
        if key not in sums:
            raise PtctrlError(f"J0 must be a number, 'I_p+I_s+I_t' or 'I_p+I_t', not '{J0}'")
        return sum(v[k] for k in sums[key]), " + ".join(p.split(".")[1] for p in sums[key])
    value = float(J0)
    if not (np.isfinite(value) and value > 0):
        raise PtctrlError(f"J0 must be positive, got {J0}")
    return value, "given"


def _guesses(label: str, v: Mapping[str, float]) -> list[dict[str, float]]:
    """The reference trim, and the same scaled to the geometry (τ ∝ ρ r_p⁵ w², Q ∝ A r_p w)."""
    torque = v["converter.rho"] * v["converter.r_p"] ** 5 / (_REF["rho"] * _REF["r_p"] ** 5)
    flow = v["converter.A"] * v["converter.r_p"] / (_REF["A"] * _REF["r_p"])
    ref = dict(_GUESS[label])
    scaled = dict(ref)
    if label == "multiplication":
        speed = 1.0 / np.sqrt(torque)
        scaled[W_P], scaled[W_T] = ref[W_P] * speed, ref[W_T] * speed
        scaled[Q] = ref[Q] * flow * speed
    else:
        scaled[PUMP_TORQUE] *= torque
        scaled[TURBINE_TORQUE] *= torque
        scaled[Q] *= flow
    return [ref, scaled]


_DEFINITIONS = {
    # regime: (stator mode, held values (thesis), free inputs)
    "multiplication": ("locked", {PUMP_TORQUE: 100.0, TURBINE_TORQUE: -150.0}, ()),
    "coupling": ("free", {W_P: 223.0, W_T: 205.0}, (PUMP_TORQUE, TURBINE_TORQUE)),
    "reverse": ("free", {W_P: 165.0, W_T: 376.0}, (PUMP_TORQUE, TURBINE_TORQUE)),
}


def converter_operating_points(
    params: Mapping[str, float] | None = None, *, plant: Plant | None = None
) -> dict[str, OperatingPoint]:
    """The three operating points of thesis Table 3.2, defined consistently (notes).

    * ``multiplication``: ``τ_p = 100``, ``τ_t = −150`` N·m, stator locked → speeds, Q;
    * ``coupling``: ``w_p = 223``, ``w_t = 205`` rad/s, stator free → ``w_s``, Q, torques;
    * ``reverse``: ``w_p = 165``, ``w_t = 376`` rad/s, stator free → ``w_s``, Q, torques.

    Parameters
    ----------
    params
        Converter parameters by path (``converter.A``; Table 3.1 defaults otherwise).
    plant
        A converter between torque sources (default the hybrid one of
        :func:`~ptctrl.plant.converter.benches.converter_between_torque_sources`).

    Returns
    -------
    dict
        ``{"multiplication" | "coupling" | "reverse": OperatingPoint}``.

    Raises
    ------
    OperatingPointError
        If a trim does not converge, or its stator mode is inconsistent (locked with a
        negative clutch reaction, free turning backwards).
    """
    plant = plant or converter_between_torque_sources(variant="hybrid")
    p = plant.parameter_vector(params)
    v = dict(zip(plant.parameter_names, map(float, p), strict=True))
    out = {}
    for label in CONVERTER_MODES:
        stator, held, free = _DEFINITIONS[label]
        modes = {"converter.stator": stator}
        problem = TrimProblem(plant, modes=modes, fix=list(held), free=list(free))
        point, error = None, None
        for guess in _guesses(label, v):
            try:
                point = problem.solve(held, p, guess)
                break
            except OperatingPointError as exc:
                error = exc
        if point is None:
            raise OperatingPointError(f"{label} operating point: {error}")
        _check_stator(label, point)
        out[label] = point
    return out


def _check_stator(label: str, op: OperatingPoint) -> None:
    tau_s, w_s = op["converter.tau_s"], op[W_S]
    if op.modes["converter.stator"] == "locked" and tau_s < 0:
        raise OperatingPointError(
            f"{label}: the stator is locked but its clutch reaction is {tau_s:.4g} N·m < 0"
        )
    if op.modes["converter.stator"] == "free" and w_s < 0:
        raise OperatingPointError(
            f"{label}: the free stator turns backwards (w_s = {w_s:.4g} rad/s)"
        )


def converter_cases(
    params: Mapping[str, float] | None = None,
    points: Mapping[str, OperatingPoint] | None = None,
) -> dict[str, DampingCase]:
    """The converter's three :class:`DampingCase` (inputs ``τ_p, τ_t``, outputs ``w_p, w_t``;
    steps compare ``w_p, w_t, Q``; the sweep is pump-side (``Gpt``) in the forward modes and
    turbine-side (``Gtp``) in reverse, as thesis Figs 3.32–3.34)."""
    plant = converter_between_torque_sources(variant="hybrid")
    points = points or converter_operating_points(params, plant=plant)
    text = {
        "multiplication": "torque multiplication (before the coupling point), stator locked",
        "coupling": "coupling (after the coupling point), stator free",
        "reverse": "reverse flow (turbine drives the pump), stator free",
    }
    return {
        label: DampingCase(
            plant=plant,
            operating_point=points[label],
            inputs=(PUMP_TORQUE, TURBINE_TORQUE),
            outputs=(W_P, W_T),
            transfer_functions=CONVERTER_TRANSFER_FUNCTIONS,
            step_outputs=(W_P, W_T, Q),
            sweep="Gtp" if label == "reverse" else "Gpt",
            sweep_amplitude=10.0,
            step_fraction=0.01,
            point_fields=CONVERTER_POINT_FIELDS,
            reference=THESIS_TABLE_3_2[label],
            reference_label="thesis Table 3.2",
            description=text[label],
            labels=CONVERTER_LABELS,
        )
        for label in CONVERTER_MODES
    }


def _max_locked_torque(plant: Plant, p: np.ndarray, w_p: float) -> tuple[float, float]:
    """Largest pump torque a locked-stator converter absorbs at pump speed ``w_p`` over
    turbine speeds 0…w_p (N·m), and the turbine speed where it occurs (rad/s)."""
    problem = TrimProblem(
        plant,
        modes={"converter.stator": "locked"},
        fix=[W_P, W_T],
        free=[PUMP_TORQUE, TURBINE_TORQUE],
    )
    scale = (w_p / 207.0) ** 2
    guess = {Q: 0.067 * w_p / 207.0, PUMP_TORQUE: 91.0 * scale, TURBINE_TORQUE: -184.0 * scale}
    best = (-np.inf, 0.0)
    for w_t in np.linspace(0.0, w_p, 24):
        try:
            op = problem.solve({W_P: w_p, W_T: w_t}, p, guess)
        except OperatingPointError:
            continue
        guess = {Q: op[Q], PUMP_TORQUE: op[PUMP_TORQUE], TURBINE_TORQUE: op[TURBINE_TORQUE]}
        if op[PUMP_TORQUE] > best[0]:
            best = (op[PUMP_TORQUE], w_t)
    return best


def _free_stator_at_torque(
    plant: Plant, p: np.ndarray, w_p: float, tau: float, guess: Mapping[str, float]
) -> OperatingPoint | None:
    """Free-stator steady state with ``w_p`` and ``τ_p = −τ_t = tau`` held (no w_s bound)."""
    problem = TrimProblem(
        plant,
        modes={"converter.stator": "free"},
        fix=[W_P, PUMP_TORQUE, TURBINE_TORQUE],
        steady=[W_P, W_T, Q],
    )
    try:
        return problem.solve({W_P: w_p, PUMP_TORQUE: tau, TURBINE_TORQUE: -tau}, p, guess)
    except OperatingPointError:
        return None


def table_3_2_notes(
    points: Mapping[str, OperatingPoint], params: Mapping[str, float] | None = None
) -> tuple[str, ...]:
    """Paragraphs explaining why the trimmed points differ from the printed Table 3.2.

    Computes the largest pump torque a locked-stator converter absorbs at 207 and 223
    rad/s, and the free-stator state that would carry the thesis's 150 N·m at 223 rad/s.
    """
    plant = converter_between_torque_sources(variant="hybrid")
    p = plant.parameter_vector(params)
    m, c, r = points["multiplication"], points["coupling"], points["reverse"]
    tau207, _ = _max_locked_torque(plant, p, 207.0)
    tau223, _ = _max_locked_torque(plant, p, 223.0)
    notes = [
        "Before coupling (multiplication): the thesis lists τ_p = 100 N·m, τ_t = −150 N·m "
        "at w_p = w_t = 207 rad/s. That point does not exist with the Table 3.1 data: with "
        f"the stator locked the converter absorbs at most {tau207:.1f} N·m at 207 rad/s "
        "(at stall, w_t = 0), and at equal speeds a torque ratio of 1.5 is impossible. The "
        "torques are kept and trim finds the speeds: "
        f"w_p = {m[W_P]:.3f}, w_t = {m[W_T]:.3f} rad/s (speed ratio {m[W_T] / m[W_P]:.3f}), "
        f"Q = {m[Q]:.6f} m³/s, stator reaction τ_s = {m['converter.tau_s']:.3f} N·m ≥ 0 "
        "(locked is consistent).",
    ]
    alt = _free_stator_at_torque(plant, p, 223.0, 150.0, {W_T: 91.0, W_S: -299.0, Q: 0.0599})
    alt_text = (
        f"with a free stator, 150 N·m at w_p = 223 rad/s is a steady state only at "
        f"w_t = {alt[W_T]:.1f} rad/s with the stator turning backwards at "
        f"w_s = {alt[W_S]:.1f} rad/s, which the one-way clutch forbids"
        if alt is not None
        else "no free-stator steady state carries 150 N·m at w_p = 223 rad/s"
    )
    notes.append(
        "After coupling: the thesis lists τ_p = −τ_t = 150 N·m at w_p = 223, w_t = 205 "
        "rad/s. With the stator locked the converter absorbs at most "
        f"{tau223:.1f} N·m at 223 rad/s, and {alt_text} (the thesis's own equilibrium has a "
        "backward-turning stator). The speeds are kept and trim finds the rest: "
        f"w_s = {c[W_S]:.3f} rad/s ≥ 0, Q = {c[Q]:.6f} m³/s, τ_p = −τ_t = "
        f"{c[PUMP_TORQUE]:.3f} N·m."
    )
    notes.append(
        "Reverse flow: the speeds 165 / 376 rad/s are kept; with the energy-consistent "
        "reverse-flow equations (the printed eqs. 3.6–3.9 are not energy consistent and "
        "give an unstable fluid pole at this point) the converter carries "
        f"τ_t = −τ_p = {r[TURBINE_TORQUE]:.2f} N·m instead of the printed 150 N·m, with "
        f"Q = {r[Q]:.6f} m³/s < 0 and the stator free at w_s = {r[W_S]:.3f} rad/s."
    )
    return tuple(notes)


def converter_damping(
    params: Mapping[str, float] | None = None,
    *,
    J0: float | str | None = None,
    omega: np.ndarray | None = None,
    quick: bool = False,
    sweep_frequencies: Sequence[float] | None = None,
    validate: bool = True,
    options: SolverOptions | None = None,
) -> DampingAnalysis:
    """Damping characteristics of the converter in its three regimes (thesis §3.3).

    Parameters
    ----------
    params
        Converter parameters by path (Table 3.1 defaults otherwise).
    J0
        Normalisation inertia: a number [kg·m²], ``"I_p+I_s+I_t"`` (default, the thesis
        text) or ``"I_p+I_t"`` (what the published gains fit).
    omega
        Frequency grid [rad/s] (default ``logspace(-1, 3, 400)``).
    quick
        Sweep only :data:`QUICK_SWEEP_FREQUENCIES_HZ` (else :data:`SWEEP_FREQUENCIES_HZ`).
    sweep_frequencies
        Explicit sweep frequencies [Hz] (overrides ``quick``).
    validate
        Run the step and sweep checks on the hybrid nonlinear converter.
    options
        Integrator settings of the validation runs.

    Returns
    -------
    DampingAnalysis
        Labels ``"multiplication"``, ``"coupling"``, ``"reverse"``; transfer functions
        ``Gpp, Gpt, Gtp, Gtt`` as in the module docstring (``G_from,to``), normalised.
    """
    j0, j0_label = normalisation_inertia(J0, params)
    points = converter_operating_points(params)
    cases = converter_cases(params, points)
    if sweep_frequencies is None:
        sweep_frequencies = QUICK_SWEEP_FREQUENCIES_HZ if quick else SWEEP_FREQUENCIES_HZ
    notes = (
        *table_3_2_notes(points, params),
        f"Normalisation: G₀ = 1/(J₀ s) with J₀ = {j0_label} = {j0:.4g} kg·m²"
        + (
            " (the thesis text; the notes observe that the published gains fit "
            "I_p + I_t, selectable with J0='I_p+I_t')."
            if j0_label == "I_p + I_s + I_t"
            else "."
        ),
    )
    return damping_analysis(
        cases,
        J0=j0,
        interpretation=(CONVERTER_INTERPRETATION,),
        sweep_notes=(CONVERTER_SWEEP_NOTE,),
        omega=omega,
        validate=validate,
        sweep_frequencies=sweep_frequencies,
        normalisation_label=j0_label,
        title="Torque converter damping characteristics (thesis §3.3)",
        notes=notes,
        options=options,
    )
