"""Burn laws of the two-zone model: Wiebe and Blizard–Keck turbulent entrainment.

Either law sets the burned mass ``m_b`` (notes: not both). Equation numbers are the
thesis's (Chapter 4); "notes" is ``engine-model-notes.md``. Angles in rad, SI units;
functions take CasADi symbols or floats.

**Wiebe** (4.9 as corrected, Heywood 1988 eq. 9.23): the *mass fraction burned*
``x_b = 1 − exp(−a((θ − θ₀)/Δθ)^(m+1))`` (not ``V_b/V``), standard ``a = 5, m = 2``.
With a small ``a`` (the thesis's identified 2.2248) only 89 % burns within ``Δθ``: the
closed cycle keeps burning until ``x_b ≈ 1``.

**Blizard–Keck** (4.1–4.5, right as printed): entrained mass
``ṁ_e = ρ_u A_f (U_t + S_L)``, burned mass ``ṁ_b = ρ_u A_f S_L + (m_e − m_b)/τ_b`` with
``τ_b = l_t/S_L``, ``U_t = 0.08 U_i √(ρ_u/ρ_i)`` (4.3), ``l_t = 0.8 L_iv (ρ_i/ρ_u)^(3/4)``
(4.4) and the flame volume ``V_f = V_b + (m_e − m_b)/ρ_u`` (4.5). The flame area 4.6 is
wrong; the notes' spherical flame centred at the head centre, cut by the head, the piston
(clearance height ``h``) and the liner (``R = B/2``) is used instead
(:func:`flame_geometry`), inverted for the radius numerically (:func:`flame_radius`).
Laminar flame speed (missing in the thesis): Metghalchi–Keck for iso-octane
(:func:`laminar_flame_speed`).
"""

from __future__ import annotations

import functools
import math
from typing import TypeAlias

import casadi as ca

__all__ = [
    "ATM",
    "burn_duration_factor",
    "flame_geometry",
    "flame_radius",
    "inlet_gas_speed",
    "laminar_flame_speed",
    "turbulence_length",
    "turbulent_speed",
    "wiebe_angle",
    "wiebe_fraction",
    "wiebe_rate",
]

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float

#: Standard atmosphere [Pa] (reference pressure of the flame-speed law).
ATM = 101325.0
_TINY = 1e-200


# -- Wiebe ------------------------------------------------------------------------------------
def _progress(theta: Num, theta0: Num, duration: Num) -> Num:
    # floored at a tiny positive value so that s^(m+1) and its derivatives with respect to
    # m stay finite (0 and 0) before the start of combustion
    return ca.fmax((theta - theta0) / duration, _TINY)


def wiebe_fraction(theta: Num, theta0: Num, duration: Num, a: Num = 5.0, m: Num = 2.0) -> Num:
    """Mass fraction burned ``x_b = 1 − exp(−a((θ − θ₀)/Δθ)^(m+1))`` (4.9 corrected) [1].

    Zero for ``θ ≤ θ₀``; ``θ``, ``θ₀`` (start of combustion) and ``Δθ`` in rad.
    """
    s = _progress(theta, theta0, duration)
    return -ca.expm1(-a * s ** (m + 1))


def wiebe_rate(theta: Num, theta0: Num, duration: Num, a: Num = 5.0, m: Num = 2.0) -> Num:
    """``dx_b/dθ = a(m + 1)/Δθ·s^m·exp(−a s^(m+1))``, ``s = (θ − θ₀)/Δθ`` [1/rad]."""
    s = _progress(theta, theta0, duration)
    return a * (m + 1) / duration * s**m * ca.exp(-a * s ** (m + 1))


def wiebe_angle(x: Num, theta0: Num, duration: Num, a: Num = 5.0, m: Num = 2.0) -> Num:
    """Angle at which the Wiebe law reaches the fraction ``x`` (0 < x < 1) [rad]."""
    return theta0 + duration * (-ca.log1p(-x) / a) ** (1 / (m + 1))


def burn_duration_factor(
    compression_ratio: Num, rpm: Num, phi: Num, spark_deg: Num, reference: bool = True
) -> Num:
    """Relative burn-duration trend of eq. 4.12 with the notes' corrected CR factor [1].

    ``f = (3.2989 − 3.3612 r + 1.08 r²)(0.1222 + 0.9717 ν − 0.0505 ν²)
    (4.311 − 5.6383 Φ + 2.304 Φ²)(1.068 + 0.290 σ + 0.2545 σ²)`` with ``r = CR/7.5``,
    ``ν = n/1000`` (rpm), ``σ = SA/30°``. As printed, 4.12 is a dimensionless multiplier
    of an unstated reference duration (notes), so with ``reference=True`` the factor is
    divided by its value at CR 10, 3000 rpm, Φ = 1, SA 30°: multiply a calibrated ``Δθ``
    by it to follow the speed, Φ and spark trends.
    """
    r = compression_ratio / 7.5
    nu = rpm / 1000.0
    s = spark_deg / 30.0
    f = (
        (3.2989 - 3.3612 * r + 1.08 * r**2)
        * (0.1222 + 0.9717 * nu - 0.0505 * nu**2)
        * (4.311 - 5.6383 * phi + 2.304 * phi**2)
        * (1.068 + 0.290 * s + 0.2545 * s**2)
    )
    if not reference:
        return f
    return f / burn_duration_factor(10.0, 3000.0, 1.0, 30.0, reference=False)


# -- Blizard–Keck -------------------------------------------------------------------------------
def laminar_flame_speed(
    T_u: Num,
    p: Num,
    phi: Num,
    x_residual: Num = 0.0,
    phi_m: Num = 1.13,
    b_m: Num = 0.2632,
    b_phi: Num = -0.8472,
) -> Num:
    """Laminar flame speed of iso-octane/air, Metghalchi & Keck [m/s] (Heywood Table 9.3).

    ``S_L = S_L0 (T_u/298 K)^α (p/1 atm)^β (1 − 2.06 x_r^0.77)`` with
    ``S_L0 = B_m + B_φ(Φ − Φ_m)²`` (iso-octane: ``B_m = 26.32 cm/s``,
    ``B_φ = −84.72 cm/s``, ``Φ_m = 1.13``), ``α = 2.18 − 0.8(Φ − 1)``,
    ``β = −0.16 + 0.22(Φ − 1)``; ``x_r`` is the burned-gas (residual, EGR) mass fraction.
    ``S_L0`` is floored at 1 cm/s so that very lean or rich mixtures still burn slowly.
    """
    s0 = ca.fmax(b_m + b_phi * (phi - phi_m) ** 2, 0.01)
    alpha = 2.18 - 0.8 * (phi - 1)
    beta = -0.16 + 0.22 * (phi - 1)
    # if_else: x^0.77 has an infinite slope at 0, which must not reach Jacobians as 0·∞
    dilution = 1 - 2.06 * ca.if_else(x_residual > 0, ca.fmax(x_residual, 1e-300) ** 0.77, 0.0)
    return s0 * (T_u / 298.0) ** alpha * (p / ATM) ** beta * dilution


def inlet_gas_speed(bore: Num, valve_diameter: Num, valve_lift: Num, mean_piston_speed: Num) -> Num:
    """Mean inlet gas speed ``U_i = (πB²/4)·S̄_p/(π D_v L_v)`` [m/s] (through the valve
    curtain at maximum lift; a cycle constant of 4.3)."""
    return bore**2 * mean_piston_speed / (4 * valve_diameter * valve_lift)


def turbulent_speed(inlet_speed: Num, rho_u: Num, rho_i: Num) -> Num:
    """Characteristic turbulent speed ``U_t = 0.08 U_i √(ρ_u/ρ_i)`` [m/s] (4.3)."""
    return 0.08 * inlet_speed * ca.sqrt(rho_u / rho_i)


def turbulence_length(valve_lift: Num, rho_u: Num, rho_i: Num) -> Num:
    """Eddy length ``l_t = 0.8 L_iv (ρ_i/ρ_u)^(3/4)`` [m] (4.4)."""
    return 0.8 * valve_lift * (rho_i / rho_u) ** 0.75


def flame_geometry(r: Num, h: Num, R: Num) -> tuple[Num, Num]:
    """Burned volume and front area ``(V_f [m³], A_f [m²])`` of a spherical flame of radius
    ``r`` centred at the head centre, inside a flat chamber of height ``h`` and radius ``R``.

    The notes' corrected geometry, in one form for every case: with
    ``z_top = min(r, h)`` and ``z₀ = min(√max(r² − R², 0), z_top)`` (the depth to which the
    flame spans the whole bore),
    ``V_f = πR² z₀ + π[r²(z_top − z₀) − (z_top³ − z₀³)/3]``, ``A_f = 2πr(z_top − z₀)``.
    This gives ``(2/3)πr³, 2πr²`` for ``r ≤ h, R``; ``πh(r² − h²/3), 2πrh`` for
    ``h < r ≤ R``; and the notes' liner-cut forms beyond (with the contact regularised
    over 2e-3 R, see the code). ``A_f = dV_f/dr``.
    """
    z_top = ca.fmin(r, h)
    # z₀ = √(r² − R²) for r > R has an infinite slope where the flame touches the liner,
    # which stalls integrators of the sensitivity equations; z₀ = u²/√(u³ + ε⁶), u = r² − R²,
    # ε = 2e-3 R, is 0 inside the bore, C¹ at the contact and equal to √u to O(ε⁶/u³) beyond
    # (it differs from √u only while the flame is within ~0.1 mm of the liner)
    u = r**2 - R**2
    up = ca.fmax(u, 0.0)
    z0 = ca.fmin(ca.if_else(u > 0, up**2 / ca.sqrt(up**3 + (2e-3 * R) ** 6), 0.0 * r), z_top)
    V = math.pi * R**2 * z0 + math.pi * (r**2 * (z_top - z0) - (z_top**3 - z0**3) / 3)
    A = 2 * math.pi * r * (z_top - z0)
    return V, A


@functools.lru_cache(maxsize=1)
def _volume_and_slope() -> ca.Function:
    """``(r, h, R) -> (V_f, dV_f/dr)`` of :func:`flame_geometry`."""
    r, h, R = ca.SX.sym("r"), ca.SX.sym("h"), ca.SX.sym("R")
    V, _ = flame_geometry(r, h, R)
    return ca.Function("flame_volume", [r, h, R], [V, ca.jacobian(V, r)])


def flame_radius(V_f: Num, h: Num, R: Num, iterations: int = 24) -> tuple[Num, Num]:
    """Radius and front area ``(r [m], A_f [m²])`` of the flame that encloses ``V_f``.

    ``V_f(r)`` of :func:`flame_geometry` increases monotonically from 0 to the chamber
    volume ``πR²h`` at ``r_max = √(R² + h²)``; the radius is bracketed by bisection (a
    fixed number of steps, so the result is a plain expression) and polished with one
    Newton step, which also gives the right derivative ``dr/dV_f = 1/V_f'(r)`` for
    Jacobians and sensitivities. A volume beyond the chamber gives ``r_max`` and
    ``A_f = 0`` (the flame has reached every wall); in the last 0.1 % of the chamber volume
    the area is tapered so that it vanishes linearly (see the code).
    """
    r_max = ca.sqrt(R**2 + h**2)
    lo, hi = 0.0 * r_max, r_max
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        v_mid, _ = flame_geometry(mid, h, R)
        below = v_mid < V_f
        lo = ca.if_else(below, mid, lo)
        hi = ca.if_else(below, hi, mid)
    r_b = 0.5 * (lo + hi)
    # Newton step with the exact dV_f/dr (automatic differentiation of flame_geometry): then
    # dr/dV_f = 1/V_f'(r) exactly and the derivative of the bisection iterate (which has no
    # meaning) cancels from Jacobians and sensitivities
    v_b, dv_b = _volume_and_slope()(r_b, h, R)
    step = ca.if_else(dv_b > 1e-12 * R**2, (V_f - v_b) / ca.fmax(dv_b, 1e-30), 0.0)
    r = ca.fmin(ca.fmax(r_b + step, 0.0), r_max)
    _, area = flame_geometry(r, h, R)
    # near the filled chamber A_f vanishes like the square root of the remaining volume
    # ΔV, a non-Lipschitz law (finite-time arrival, ill-defined sensitivities); the factor
    # ΔV/(ΔV + 1e-3 V_ch) makes it Lipschitz and acts only in the last 0.1 % of the volume
    V_ch = math.pi * R**2 * h
    dV = ca.fmax(V_ch - V_f, 0.0)
    area = area * dV / (dV + 1e-3 * V_ch)
    return r, area
