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

The generic analysis lives in :mod:`ptctrl.analysis.damping` and the converter's operating
points and Table 3.2 notes in :mod:`ptctrl.analysis.converter_regimes`; their public names
are importable from here too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ptctrl.analysis.converter_regimes import (
    CONVERTER_MODES,
    THESIS_TABLE_3_2,
    converter_operating_points,
    table_3_2_notes,
)
from ptctrl.analysis.converter_regimes import W_P as W_P
from ptctrl.analysis.converter_regimes import W_S as W_S
from ptctrl.analysis.converter_regimes import W_T as W_T
from ptctrl.analysis.converter_regimes import Q as Q
from ptctrl.analysis.damping import (
    QUICK_SWEEP_FREQUENCIES_HZ,
    SWEEP_FREQUENCIES_HZ,
    ChannelResult,
    DampingAnalysis,
    DampingCase,
    ModeAnalysis,
    as_case,
    damping_analysis,
)
from ptctrl.analysis.damping import CaseLike as CaseLike
from ptctrl.errors import PtctrlError
from ptctrl.linearize.operating_point import OperatingPoint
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
