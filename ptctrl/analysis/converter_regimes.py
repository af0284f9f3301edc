"""The converter's three operating regimes of thesis §3.3 / Table 3.2.

:func:`converter_operating_points` trims the multiplication, coupling and reverse-flow
points of the converter between two torque sources, defined consistently (the printed
table is not); :func:`table_3_2_notes` explains, with numbers from the plant, why they
differ from the printed Table 3.2.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ptctrl.errors import OperatingPointError
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem
from ptctrl.plant.converter.benches import (
    PUMP_TORQUE,
    TURBINE_TORQUE,
    converter_between_torque_sources,
)
from ptctrl.plant.plant import Plant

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
