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
Thesis Table 3.2 defines the channels explicitly, ``G_pt = Δw_p/Δτ_t`` (the one with
right-half-plane zeros, before and after the coupling point) and ``G_tp = Δw_t/Δτ_p``:
the first index is the side whose speed responds and the second the side where the
disturbance torque enters (the usual ``G_output,input``). The names here follow the
table. The thesis prose words them the other way round: the converter "damps the high
frequency disturbances transferred from the pump to turbine side (G_pt), and vice versa
(G_tp)". The channels are listed by input:

========  ======================  =========================
name      channel                 meaning
========  ======================  =========================
``Gpp``   ``w_p / τ_p``           pump torque → pump speed
``Gtp``   ``w_t / τ_p``           pump torque → turbine speed
``Gpt``   ``w_p / τ_t``           turbine torque → pump speed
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

Operating points
----------------
:func:`converter_operating_points` trims the multiplication, coupling and reverse-flow
points of the converter between two torque sources, defined consistently (the printed
table is not); :func:`table_3_2_notes` explains, with numbers from the plant, why they
differ from the printed Table 3.2. The generic analysis is :mod:`ptctrl.analysis.damping`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ptctrl.analysis.damping import (
    QUICK_SWEEP_FREQUENCIES_HZ,
    SWEEP_FREQUENCIES_HZ,
    DampingAnalysis,
    DampingCase,
    damping_analysis,
)
from ptctrl.errors import OperatingPointError, PtctrlError
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem
from ptctrl.plant.converter.benches import (
    PUMP_TORQUE,
    TURBINE_TORQUE,
    converter_between_torque_sources,
)
from ptctrl.plant.plant import Plant
from ptctrl.sim.options import SolverOptions

__all__ = [
    "CONVERTER_CHANNEL_NAMES",
    "CONVERTER_INTERPRETATION",
    "CONVERTER_LABELS",
    "CONVERTER_MODES",
    "CONVERTER_POINT_FIELDS",
    "CONVERTER_SWEEP_NOTE",
    "CONVERTER_TRANSFER_FUNCTIONS",
    "THESIS_TABLE_3_2",
    "converter_cases",
    "converter_damping",
    "converter_operating_points",
    "normalisation_inertia",
    "table_3_2_notes",
]

# -- operating points ----------------------------------------------------------------------
#: The three operating regimes of thesis §3.3 / Table 3.2.
CONVERTER_MODES = ("multiplication", "coupling", "reverse")

W_P, W_T, W_S, Q = "converter.w_p", "converter.w_t", "converter.w_s", "converter.Q"

#: Thesis Table 3.2 equilibrium points (as printed), by regime.
THESIS_TABLE_3_2: dict[str, dict[str, float]] = {
    "multiplication": {"tau_p": 100.0, "tau_t": -150.0, "w_p": 207.0, "w_t": 207.0},
    "coupling": {"tau_p": 150.0, "tau_t": -150.0, "w_p": 223.0, "w_t": 205.0},
    "reverse": {"tau_p": -150.0, "tau_t": 150.0, "w_p": 165.0, "w_t": 376.0},
}

# Table 3.1 defaults and the reference trims, used to scale the initial guesses
_REF = {"rho": 840.0, "r_p": 0.11, "A": 0.0097}
_GUESS = {
    "multiplication": {W_P: 226.894, W_T: 128.355, Q: 0.061839},
    "coupling": {W_S: 11.420, Q: 0.034619, PUMP_TORQUE: 63.917, TURBINE_TORQUE: -63.917},
    "reverse": {W_S: 136.364, Q: -0.072621, PUMP_TORQUE: -241.30, TURBINE_TORQUE: 241.30},
}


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


# -- transfer functions, labels and report texts -------------------------------------------
#: Converter transfer functions, name -> (output, input) (``G_output,input`` as thesis
#: Table 3.2 defines them), pump-torque channels first; see the module docstring.
CONVERTER_TRANSFER_FUNCTIONS: dict[str, tuple[str, str]] = {
    "Gpp": (W_P, PUMP_TORQUE),
    "Gtp": (W_T, PUMP_TORQUE),
    "Gpt": (W_P, TURBINE_TORQUE),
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
    "as one rigid inertia J₀. The cross channels Gtp (pump torque → turbine speed) and Gpt "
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

#: How the report names the converter's channels: as thesis Table 3.2 defines them.
CONVERTER_CHANNEL_NAMES = (
    "Names follow the explicit definitions of thesis Table 3.2: G_ab is the response "
    "of the speed on side a to a torque on side b, so Gpt = w_p/τ_t (the channel with "
    "right-half-plane zeros, before and after the coupling point) and Gtp = w_t/τ_p. "
    "The thesis prose words them the other way round "
    '("from the pump to turbine side (G_pt), and vice versa (G_tp)").'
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
    steps compare ``w_p, w_t, Q``; the sweep is pump-side (``Gtp``) in the forward modes and
    turbine-side (``Gpt``) in reverse, as thesis Figs 3.32–3.34)."""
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
            sweep="Gpt" if label == "reverse" else "Gtp",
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
        ``Gpp, Gtp, Gpt, Gtt`` as in the module docstring (``G_output,input``, thesis
        Table 3.2), normalised.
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
        channel_notes=(CONVERTER_CHANNEL_NAMES,),
        omega=omega,
        validate=validate,
        sweep_frequencies=sweep_frequencies,
        normalisation_label=j0_label,
        title="Torque converter damping characteristics (thesis §3.3)",
        notes=notes,
        options=options,
    )
