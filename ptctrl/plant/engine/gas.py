"""Gas-exchange relations of SI engines as pure, smooth CasADi functions.

Shared by the mean-value engine (:mod:`ptctrl.plant.engine.mean_value`) and, later, the
crank-angle engine. Every function takes CasADi symbols (``SX``/``MX``) or numbers and
returns an expression of the same kind; nothing here holds state. Units are SI throughout
(Pa, K, kg/s, m, m², rad, rad/s) unless a docstring says otherwise.

Equation numbers refer to the thesis (Chapter 4) and to the corrections in
``engine-model-notes.md`` ("notes"). Piecewise relations are joined so that the result is
at least once continuously differentiable (C¹) in the states, as linearization, trim
(Newton) and MPC need; the few ``if_else`` that remain select between branches that meet
with equal value and slope.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import casadi as ca

from ptctrl.units import rad_s_to_rpm

__all__ = [
    "AFR_STOICH_ISOOCTANE",
    "ETA_N_RPM",
    "GAMMA_AIR",
    "LHV_ISOOCTANE",
    "PI_LIN",
    "R_AIR",
    "critical_pressure_ratio",
    "displaced_volume",
    "eta_n_coefficients_si",
    "flow_function",
    "idle_bypass",
    "manifold_derivatives",
    "mbt_spark_advance",
    "mean_piston_speed",
    "orifice_flow",
    "restriction_flow",
    "smooth_clamp",
    "smooth_max",
    "smooth_min",
    "smooth_step",
    "softplus",
    "speed_density_flow",
    "throttle_angle",
    "throttle_area",
    "throttle_flow",
    "throttle_open_area",
    "upstream_weight",
    "volumetric_efficiency",
]

#: Specific gas constant of air [J/(kg·K)].
R_AIR = 287.0
#: Ratio of specific heats of air [1].
GAMMA_AIR = 1.4
#: Stoichiometric air/fuel mass ratio of iso-octane C8H18 (notes; not 14.6) [1].
AFR_STOICH_ISOOCTANE = 15.03
#: Lower heating value of iso-octane (notes) [J/kg].
LHV_ISOOCTANE = 44.3e6
#: Pressure ratio above which the orifice flow function is replaced by its smooth
#: near-equilibrium (linear-at-1) form (notes, "linearise near pressure ratio 1").
PI_LIN = 0.97
#: Speed factor of the volumetric efficiency from the notes, ``η_n = c0 + c1·n + c2·n²``
#: with ``n`` in rpm: ``(c0 [1], c1 [1/rpm], c2 [1/rpm²])``.
ETA_N_RPM = (0.72, 1.03e-4, -1.47e-8)

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float


# -- smooth primitives ---------------------------------------------------------------------
def softplus(x: Num, eps: Num = 1.0) -> Num:
    """Smooth ``max(x, 0)``: ``eps·log(1 + exp(x/eps))``, evaluated without overflow.

    Exact to double precision once ``|x| > 40·eps``; ``eps`` has the unit of ``x``.
    """
    return ca.fmax(x, 0) + eps * ca.log1p(ca.exp(-ca.fabs(x) / eps))


def smooth_max(a: Num, b: Num, eps: Num) -> Num:
    """Smooth ``max(a, b)`` (softplus of the difference); error at most ``eps·ln 2``."""
    return b + softplus(a - b, eps)


def smooth_min(a: Num, b: Num, eps: Num) -> Num:
    """Smooth ``min(a, b)``; error at most ``eps·ln 2``."""
    return b - softplus(b - a, eps)


def smooth_clamp(x: Num, lo: Num, hi: Num, eps: Num) -> Num:
    """Smooth saturation of ``x`` to ``[lo, hi]`` (exact to 1e-16 inside by > 40·eps)."""
    return lo + softplus(x - lo, eps) - softplus(x - hi, eps)


def smooth_step(x: Num, width: Num) -> Num:
    """Smooth unit step ``½(1 + tanh(x/width))`` (0 for ``x ≪ -width``, 1 for ``x ≫ width``)."""
    return 0.5 * (1 + ca.tanh(x / width))


# -- geometry --------------------------------------------------------------------------------
def displaced_volume(bore: Num, stroke: Num, n_cyl: Num) -> Num:
    """Total displaced volume ``V_d = N_cyl·(π/4)·B²·S`` [m³] (B, S in m)."""
    return n_cyl * math.pi / 4 * bore**2 * stroke


def mean_piston_speed(stroke: Num, w: Num) -> Num:
    """Mean piston speed ``S̄_p = 2·S·n/60 = S·w/π`` [m/s] (S in m, w in rad/s)."""
    return stroke * w / math.pi


# -- throttle (4.23 corrected) ------------------------------------------------------------------
def throttle_angle(u: Num, psi_closed: Num, psi_open: Num = math.pi / 2) -> Num:
    """Plate angle ψ [rad] of a normalised throttle command ``u`` [1].

    ``u = 0`` is the closed plate (``ψ₀``, 7° in the thesis), ``u = 1`` wide open
    (``ψ = 90°``); the angle is linear in between and the map is not clamped (see
    :func:`throttle_area` for what the area does outside).
    """
    return psi_closed + u * (psi_open - psi_closed)


def throttle_open_area(D: Num, d: Num) -> Num:
    """Open area of a throttle bore ``D`` with a pin ``d`` across it [m²].

    The pin (and the plate edge-on behind it) blocks the circular band of width ``d``:
    ``πD²/4 − [(d/2)·√(D² − d²) + (D²/2)·arcsin(d/D)]``. This is the value the 4.23
    formula reaches at ``ψ_max``, and it is what the notes' thin-pin form ``πD²/4 − d·D``
    approximates (their difference is ``O(d³/D)``, 0.2 % of the open area at d/D = 1/6).
    """
    band = d / 2 * ca.sqrt(D**2 - d**2) + D**2 / 2 * ca.asin(d / D)
    return math.pi * D**2 / 4 - band


def throttle_area(psi: Num, D: Num, d: Num, psi_closed: Num, leak_area: Num = 0.0) -> Num:
    """Flow area of a butterfly throttle [m²]: thesis 4.23 with the notes' correction.

    For ``ψ₀ ≤ ψ ≤ ψ_max = arccos((d/D)·cos ψ₀)`` (thesis 4.23, last term
    ``−(D²/2)·arcsin(d/D)`` as corrected in the notes)::

        A = (πD²/4)(1 − cos ψ/cos ψ₀) + (d/(2 cos ψ))·√(D² cos²ψ − d² cos²ψ₀)
            + (D² cos ψ/(2 cos ψ₀))·arcsin(d cos ψ₀/(D cos ψ))
            − (d/2)·√(D² − d²) − (D²/2)·arcsin(d/D)

    which is zero at ``ψ₀``. Beyond ``ψ_max`` the plate lies inside the pin's shadow and
    the area stays at :func:`throttle_open_area`; the formula meets it there with zero
    slope, so the join is C¹. Below ``ψ₀`` (a command under 0) the area is continued C¹
    by ``s·δ·(exp((ψ − ψ₀)/δ) − 1)`` with ``s = dA/dψ(ψ₀)`` and ``δ = leak/(2s)``: it
    falls smoothly towards ``−leak/2``, so the total never drops below half the leak.

    Parameters
    ----------
    psi
        Plate angle [rad] (0 = plate across the bore).
    D, d
        Throttle bore and pin diameter [m].
    psi_closed
        Plate angle of the closed throttle ψ₀ [rad].
    leak_area
        Leak area added at every angle (plate clearance, idle bypass) [m²].
    """
    c0 = ca.cos(psi_closed)
    a_open = throttle_open_area(D, d)
    psi_max = ca.acos(d / D * c0)
    # each branch is evaluated everywhere; if_else discards the values (NaN beyond
    # psi_max, overflow far below psi_0) of the branch it does not select, and their
    # derivatives, so no clamp (whose one-sided slope would halve the derivative at the
    # joins) is needed
    c = ca.cos(psi)
    root = ca.sqrt(D**2 * c**2 - d**2 * c0**2)
    arg = d * c0 / (D * c)
    formula = (
        math.pi * D**2 / 4 * (1 - c / c0)
        + d / (2 * c) * root
        + D**2 * c / (2 * c0) * ca.asin(arg)
        - d / 2 * ca.sqrt(D**2 - d**2)
        - D**2 / 2 * ca.asin(d / D)
    )
    slope = ca.tan(psi_closed) * (
        math.pi * D**2 / 4 + d / 2 * ca.sqrt(D**2 - d**2) - D**2 / 2 * ca.asin(d / D)
    )
    delta = ca.fmax(leak_area, 1e-12) / (2 * slope)
    below = slope * delta * ca.expm1((psi - psi_closed) / delta)
    geometric = ca.if_else(psi < psi_closed, below, ca.if_else(psi < psi_max, formula, a_open))
    return geometric + leak_area


# -- compressible orifice flow (4.24 corrected) -----------------------------------------------
def critical_pressure_ratio(gamma: Num) -> Num:
    """``Π_cr = (2/(γ + 1))^(γ/(γ − 1))`` (0.528 for air)."""
    return (2 / (gamma + 1)) ** (gamma / (gamma - 1))


def _psi_subsonic(pi: Num, gamma: Num) -> Num:
    return ca.sqrt(2 * gamma / (gamma - 1) * (pi ** (2 / gamma) - pi ** ((gamma + 1) / gamma)))


def flow_function(pi: Num, gamma: Num = GAMMA_AIR, pi_lin: Num = PI_LIN) -> Num:
    """Dimensionless isentropic orifice flow ``Ψ(Π)``, ``Π = p_down/p_up`` in ``[0, 1]``.

    Thesis 4.24 as corrected in the notes: subsonic
    ``Ψ = √(2γ/(γ − 1)·(Π^(2/γ) − Π^((γ+1)/γ)))`` (the printed ``2^(γ/(γ−1))`` made the
    two branches disagree), choked ``Ψ = √γ·(2/(γ + 1))^((γ+1)/(2(γ−1)))`` for
    ``Π ≤ Π_cr``; the two meet with equal value and zero slope. The subsonic form has an
    infinite slope at ``Π = 1``; above ``pi_lin`` it is replaced by
    ``a(1 − Π) + b(1 − Π)²`` matching value and slope at ``pi_lin`` (C¹) and zero with a
    finite slope at ``Π = 1`` (continued to ``Π > 1``, where it turns negative; use
    :func:`orifice_flow` for flow in both directions). Requires ``Π_cr < pi_lin < 1``.
    """
    pi_cr = critical_pressure_ratio(gamma)
    choked = ca.sqrt(gamma) * (2 / (gamma + 1)) ** ((gamma + 1) / (2 * (gamma - 1)))
    sub = _psi_subsonic(pi, gamma)  # NaN above 1 is discarded by if_else (see above)
    # value and slope of the subsonic branch at pi_lin
    psi_l = _psi_subsonic(pi_lin, gamma)
    dpsi_l = (
        gamma
        / (gamma - 1)
        * ((2 / gamma) * pi_lin ** (2 / gamma - 1) - (gamma + 1) / gamma * pi_lin ** (1 / gamma))
        / psi_l
    )
    x_l = 1 - pi_lin
    s_l = -dpsi_l  # slope with respect to x = 1 - Π (positive)
    b = (s_l * x_l - psi_l) / x_l**2
    a = (2 * psi_l - s_l * x_l) / x_l
    x = 1 - pi
    near = a * x + b * x**2
    return ca.if_else(pi <= pi_cr, choked, ca.if_else(pi <= pi_lin, sub, near))


def upstream_weight(p_a: Num, p_b: Num, pi_lin: Num = PI_LIN) -> Num:
    """Smooth weight (0…1) of side ``a`` as the upstream side of a flow between a and b.

    ``½(1 + tanh((p_a − p_b)/w))`` with ``w = (1 − pi_lin)·(p_a + p_b)/8``: 1 when ``a``
    is clearly upstream, ½ at equal pressures. Used for the temperature (density,
    enthalpy) and composition a flow carries, so that flows that may reverse stay C¹.
    """
    width = (1 - pi_lin) * (p_a + p_b) / 8
    return smooth_step(p_a - p_b, width)


def orifice_flow(
    cd_area: Num,
    p_a: Num,
    T_a: Num,
    p_b: Num,
    T_b: Num,
    gamma: Num = GAMMA_AIR,
    R: Num = R_AIR,
    pi_lin: Num = PI_LIN,
) -> Num:
    """Compressible mass flow from side ``a`` to side ``b`` through an orifice [kg/s].

    ``ṁ = C_D·A·p_up/√(R·T_up)·Ψ(p_down/p_up)`` (thesis 4.24 corrected; also the EGR
    valve, 4.33 in compressible form as the notes ask), negative when ``b`` is upstream.
    ``T_up`` is blended between ``T_a`` and ``T_b`` with :func:`upstream_weight`, which is
    ½ at equal pressures: the forward and reverse branches then meet with equal value (0)
    and equal slope, so the flow is C¹ through ``p_a = p_b``.

    Parameters
    ----------
    cd_area
        Discharge coefficient times flow area [m²].
    p_a, T_a, p_b, T_b
        Pressures [Pa] and temperatures [K] on the two sides.
    gamma, R
        Ratio of specific heats [1] and gas constant [J/(kg·K)].
    pi_lin
        See :func:`flow_function`.
    """
    sigma = upstream_weight(p_a, p_b, pi_lin)
    T_up = sigma * T_a + (1 - sigma) * T_b
    scale = cd_area / ca.sqrt(R * T_up)
    forward = scale * p_a * flow_function(p_b / p_a, gamma, pi_lin)
    reverse = scale * p_b * flow_function(p_a / p_b, gamma, pi_lin)
    return ca.if_else(p_a >= p_b, forward, -reverse)


def restriction_flow(
    cd_area: Num,
    p_a: Num,
    T_a: Num,
    p_b: Num,
    T_b: Num,
    R: Num = R_AIR,
    dp_reg: Num = 500.0,
) -> Num:
    """Incompressible restriction flow from ``a`` to ``b`` [kg/s] (thesis 4.32).

    ``ṁ = C_D·A·√(2ρ_up·|Δp|)·sign(Δp)`` with ``Δp = p_a − p_b`` (4.32:
    ``ρ = p_exh/(R·T_exh)``). The square root is regularised as
    ``Δp·(Δp² + dp_reg²)^(-1/4)`` — equal to the original for ``|Δp| ≫ dp_reg`` and linear
    (finite slope) near zero — and the upstream density is blended with
    :func:`upstream_weight`, so the flow is smooth in both directions.
    """
    sigma = smooth_step(p_a - p_b, dp_reg)
    rho = sigma * p_a / (R * T_a) + (1 - sigma) * p_b / (R * T_b)
    dp = p_a - p_b
    return cd_area * ca.sqrt(2 * rho) * dp * (dp**2 + dp_reg**2) ** (-0.25)


# -- cylinder filling -----------------------------------------------------------------------------
def eta_n_coefficients_si(
    c_rpm: Sequence[float] = ETA_N_RPM,
) -> tuple[float, float, float]:
    """Convert ``η_n`` coefficients for ``n`` in rpm to ``w`` in rad/s (``n = 30w/π``)."""
    k = rad_s_to_rpm(1.0)  # rpm per rad/s
    return (float(c_rpm[0]), float(c_rpm[1]) * k, float(c_rpm[2]) * k**2)


def volumetric_efficiency(
    w: Num,
    p_m: Num,
    p_exh: Num,
    r_c: Num,
    gamma: Num = GAMMA_AIR,
    coefficients: Sequence[Num] | None = None,
    floor: Num = 0.05,
) -> Num:
    """Volumetric efficiency ``η_v = η_n(w)·[r_c − (p_exh/p_m)^(1/γ)]/(r_c − 1)`` [1] (notes).

    ``η_n = c0 + c1·w + c2·w²`` with ``w`` the crank speed [rad/s]; the default
    coefficients are the notes' ``0.72 + 1.03e−4·n − 1.47e−8·n²`` (``n`` in rpm) converted
    with :func:`eta_n_coefficients_si`. The bracket is the residual-gas (back-flow) factor;
    ``r_c`` is the compression ratio, ``p_m``/``p_exh`` intake/exhaust pressures [Pa].

    The bracket turns negative for ``p_m < p_exh/r_c^γ`` (0.04 bar: deep overrun with the
    throttle shut), which would make the cylinders push gas back into the manifold; it is
    floored smoothly by :func:`softplus` with width ``floor`` (exact to 1e-16 while the
    bracket exceeds ``40·floor``, i.e. everywhere above about 0.06 bar).
    """
    c0, c1, c2 = eta_n_coefficients_si() if coefficients is None else coefficients
    eta_n = c0 + c1 * w + c2 * w**2
    return eta_n * softplus(r_c - (p_exh / p_m) ** (1 / gamma), floor) / (r_c - 1)


def speed_density_flow(eta_v: Num, V_d: Num, w: Num, p_m: Num, T_m: Num, R: Num = R_AIR) -> Num:
    """Cylinder mass flow of a four-stroke engine [kg/s] (thesis 4.28 corrected).

    ``ṁ_cyl = η_v·V_d·(n/120)·p_m/(R·T_m) = η_v·V_d·w/(4π)·p_m/(R·T_m)`` with ``V_d`` the
    *total* displaced volume (:func:`displaced_volume`). The printed 4.28 writes
    ``S·π·B²·n``: that is ``4·(π/4)·B²·S``, the total displacement only for exactly four
    cylinders; ``N_cyl·(π/4)·B²·S`` is the general form.
    """
    return eta_v * V_d * w / (4 * math.pi) * p_m / (R * T_m)


# -- filling-and-emptying volume (4.26, 4.27) ----------------------------------------------------
def manifold_derivatives(
    p: Num,
    T: Num,
    V: Num,
    inflows: Sequence[tuple[Num, Num]],
    outflow: Num,
    gamma: Num = GAMMA_AIR,
    R: Num = R_AIR,
) -> tuple[Num, Num]:
    """``(dp/dt [Pa/s], dT/dt [K/s])`` of an adiabatic, ideal-gas volume (thesis 4.26, 4.27).

    ``dp/dt = γR/V·(Σ ṁ_i·T_i − ṁ_out·T)`` and
    ``dT/dt = R·T²/(p·V)·(Σ ṁ_i·(γ·T_i/T − 1) − ṁ_out·(γ − 1))``.

    Parameters
    ----------
    p, T, V
        Pressure [Pa], temperature [K] and volume [m³] of the gas.
    inflows
        ``(ṁ_i [kg/s], T_i [K])`` of each inflow; ``T_i`` is the temperature the stream
        carries in (for a stream that may reverse, the blended upstream temperature).
    outflow
        Mass flow leaving at the volume's own temperature [kg/s].
    """
    h_in = sum((m * Ti for m, Ti in inflows), 0.0)
    dp = gamma * R / V * (h_in - outflow * T)
    dT = (
        R
        * T**2
        / (p * V)
        * (sum((m * (gamma * Ti / T - 1) for m, Ti in inflows), 0.0) - outflow * (gamma - 1))
    )
    return dp, dT


# -- throttle, idle bypass and MBT spark: the air path both engines share -----------------------
def throttle_flow(
    u: Num,
    bypass_area: Num,
    p_m: Num,
    T_m: Num,
    *,
    psi_closed: Num,
    D: Num,
    d: Num,
    leak_area: Num,
    cd: Num,
    p_amb: Num,
    T_amb: Num,
    gamma: Num,
    R: Num,
    pi_lin: Num,
) -> tuple[Num, Num]:
    """Mass flow through the throttle into the intake manifold and its upstream weight.

    Plate angle from the pedal ``u`` (:func:`throttle_angle`), area 4.23 corrected with the
    leak (:func:`throttle_area`) plus the idle ``bypass_area``, compressible flow 4.24
    corrected from ambient (:func:`orifice_flow`).

    Returns
    -------
    mdot, s
        Flow [kg/s] (negative when the manifold blows back) and
        :func:`upstream_weight` of ambient against the manifold.
    """
    psi = throttle_angle(u, psi_closed)
    a_th = throttle_area(psi, D, d, psi_closed, leak_area)
    mdot = orifice_flow(cd * (a_th + bypass_area), p_amb, T_amb, p_m, T_m, gamma, R, pi_lin)
    return mdot, upstream_weight(p_amb, p_m, pi_lin)


def idle_bypass(
    w: Num,
    integral: Num,
    *,
    nominal_area: Num,
    max_area: Num,
    w_idle: Num,
    kp: Num,
    ki: Num,
    tracking_time: Num,
) -> tuple[Num, Num]:
    """Idle-speed PI law on the bypass area, with back-calculation anti-windup.

    ``A_bp = A_max·sat(v)``, ``v = A_nom/A_max + k_p e + k_i I`` with the relative speed
    error ``e = (w_idle − w)/w_idle``, ``sat`` a smooth clamp to [0, 1]; the integrator
    ``İ = e + (sat(v) − v)/(k_i T_t)`` stops winding up while the bypass saturates.

    Returns
    -------
    area, integral_rate
        The bypass area in use [m²] and ``İ`` (the caller writes ``der(I) = İ``).
    """
    e = (w_idle - w) / w_idle
    v = nominal_area / max_area + kp * e + ki * integral
    u = smooth_clamp(v, 0.0, 1.0, 0.01)
    return max_area * u, e + (u - v) / (ki * tracking_time)


def mbt_spark_advance(
    w: Num, p_m: Num, x_egr: Num, p_amb: Num, c0: Num, c_w: Num, c_load: Num, c_egr: Num
) -> Num:
    """Calibrated linear MBT spark advance [rad]:
    ``σ_MBT = c0 + c_w·w + c_load·(1 − p_m/p_amb) + c_egr·x_egr``."""
    return c0 + c_w * w + c_load * (1 - p_m / p_amb) + c_egr * x_egr
