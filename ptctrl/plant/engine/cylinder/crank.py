"""Crankshaft of an in-line engine (thesis §4.1.6): gas and inertia torques, friction.

Pure CasADi expressions (floats work too). Cylinder ``i`` has its own crank angle
``θ_i`` from its firing TDC; the slider-crank kinematics are those of
:mod:`~ptctrl.plant.engine.cylinder.geometry`. Equation numbers are the thesis's; "notes"
is ``engine-model-notes.md``.

**Gas torque** (4.45 through the kinematics): ``τ_g = (p − p_cc)·A_p·ds/dθ``, i.e.
``(p − p_cc)·dV/dθ``, with ``p_cc`` the crankcase pressure under the piston.

**Moving masses.** The piston group and the small-end share of the rod (``m_rec``) move
with ``s(θ)``; the crank pin and the big-end share of the rod (``m_rot``) rotate at the
crank radius. The kinetic energy is ``½J_eff(θ)ω²`` with
``J_eff = J + N m_rot a² + m_rec Σ_i (ds/dθ)_i²``, and Lagrange's equation gives
``J_eff ω̇ + ½ J_eff'(θ) ω² = τ_g − τ_f + τ_load`` with
``½J_eff' = m_rec Σ_i (ds/dθ)_i (d²s/dθ²)_i``: the reciprocating inertia torque
``−m_rec Σ s' s'' ω²``, whose first orders cancel in a 1-2-4-3 four-cylinder and whose
second order (2θ) remains — the engine's second-order excitation.

**Friction.** Piston skirt and rings by Newton's viscosity law (4.41–4.44, corrected):
the shear force ``F = μ U_p πB (L_skirt/C_skirt + L_ring/ε_oil)`` with the instantaneous
piston speed ``U_p = (ds/dθ)ω`` (4.42 with the root corrected) and the oil film
``ε_oil = A₁ + A₂|sin θ|`` (4.43); its torque ``F·ds/dθ`` is linear in speed. The rest of
the engine friction (bearings, valve train, accessories; notes) is a Chen–Flynn mean
effective pressure ``FMEP = A + B p_max + C S̄_p + D S̄_p²`` acting as the mean torque
``FMEP·V_d,total/(4π)``; the crank joint has viscous damping ``c_d ω``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import casadi as ca

from ptctrl.plant.engine.cylinder import geometry

__all__ = [
    "FIRING_OFFSETS",
    "chen_flynn_fmep",
    "effective_inertia",
    "gas_torque",
    "inertia_torque",
    "piston_friction_force",
    "piston_friction_torque",
]

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float

#: Start of each cylinder's cycle (intake TDC) after cylinder 1's [rad], firing order
#: 1-2-4-3 at 180° intervals: cylinder 1 at 0, 2 at 180°, 4 at 360°, 3 at 540°.
FIRING_OFFSETS = {1: 0.0, 2: math.pi, 3: 3 * math.pi, 4: 2 * math.pi}


def gas_torque(p: Num, p_crankcase: Num, theta: Num, bore: Num, stroke: Num, rod: Num) -> Num:
    """Gas torque of one cylinder ``(p − p_cc)·dV/dθ`` [N·m] (4.45 through the crank)."""
    return (p - p_crankcase) * geometry.volume_derivative(theta, bore, stroke, rod)


def effective_inertia(
    J: Num, m_rot: Num, m_rec: Num, thetas: Sequence[Num], stroke: Num, rod: Num
) -> Num:
    """``J_eff(θ) = J + N m_rot a² + m_rec Σ (ds/dθ)_i²`` [kg·m²]."""
    a = stroke / 2
    rec = sum((geometry.piston_speed_factor(t, stroke, rod) ** 2 for t in thetas), 0.0)
    return J + len(thetas) * m_rot * a**2 + m_rec * rec


def inertia_torque(m_rec: Num, thetas: Sequence[Num], w: Num, stroke: Num, rod: Num) -> Num:
    """Reciprocating inertia torque ``−½J_eff'(θ)ω² = −m_rec Σ s' s'' ω²`` [N·m]."""
    total = sum(
        (
            geometry.piston_speed_factor(t, stroke, rod)
            * geometry.piston_acceleration_factor(t, stroke, rod)
            for t in thetas
        ),
        0.0,
    )
    return -m_rec * total * w**2


def piston_friction_force(
    theta: Num,
    w: Num,
    bore: Num,
    stroke: Num,
    rod: Num,
    mu: Num,
    skirt_length: Num,
    skirt_clearance: Num,
    ring_length: Num,
    film_a1: Num,
    film_a2: Num,
) -> Num:
    """Viscous piston friction force ``μ U_p πB (L_s/C_s + L_r/ε_oil)`` [N] (4.41, 4.43).

    Positive along the piston velocity (it opposes it); ``ε_oil = A₁ + A₂|sin θ|`` [m].
    """
    u_p = geometry.piston_speed(theta, w, stroke, rod)
    film = film_a1 + film_a2 * ca.fabs(ca.sin(theta))
    return mu * u_p * math.pi * bore * (skirt_length / skirt_clearance + ring_length / film)


def piston_friction_torque(theta: Num, w: Num, bore: Num, stroke: Num, rod: Num, **kw: Num) -> Num:
    """Friction torque of one piston on the crank ``F·ds/dθ`` [N·m] (≥ 0 for ω ≥ 0).

    Keyword arguments as :func:`piston_friction_force`. The friction work per cycle over
    the displacement is the piston FMEP of 4.44.
    """
    force = piston_friction_force(theta, w, bore, stroke, rod, **kw)
    return force * geometry.piston_speed_factor(theta, stroke, rod)


def chen_flynn_fmep(p_max: Num, mean_piston_speed: Num, A: Num, B: Num, C: Num, D: Num) -> Num:
    """Chen–Flynn friction mean effective pressure ``A + B p_max + C S̄_p + D S̄_p²`` [Pa]."""
    return A + B * p_max + C * mean_piston_speed + D * mean_piston_speed**2
