"""Hrovat–Tobler fluid equations of a three-element torque converter.

Pure functions of CasADi expressions, shared by the component and by anyone who wants the
fluid torques or losses alone. References: Hrovat & Tobler (1985), J. Franklin Inst.
319(1/2); thesis eqs. 3.1–3.4 (forward) and the corrected reverse flow of
``torque-converter-notes.md``.

Conventions
-----------
``T_i`` is the torque element *i* exerts on the fluid; the element equation is
``I_i ẇ_i + ρ S_i Q̇ = τ_i − T_i``. ``H`` is the flow equation's right side [Pa], positive
pushing ``Q`` forward: ``H = Σ w_i T_i / Q ∓ P_L`` (the loss always opposes the flow).

Forward flow (pump → turbine → stator → pump): exit angular momenta per unit mass
``L_i = r_i² w_i + r_i V tan α_i`` with ``V = Q/A`` (thesis 3.1–3.3), shock losses at the
three inlets and a friction loss (Hrovat–Tobler eqs. 23–24, not printed in the thesis).

Reverse flow (pump → stator → turbine → pump): each element is traversed backwards between
the same radii as in forward flow, so the fluid leaves the pump at ``r_s``, the stator at
``r_t`` and the turbine at ``r_p`` (this is what thesis 3.6–3.8 do). The flow equation is
derived from the same momentum exchange (``H = Σ w_i T_i / Q + P_L``), which makes it energy
consistent; its quadratic speed terms have the opposite sign to the printed eq. 3.9, whose
form gives an unstable fluid pole (+500 s⁻¹) at the thesis's reverse operating point.

With unit shock coefficients both branches agree at ``Q = 0`` (the flow equation is C⁰
there, with a kink); :func:`blend` joins them smoothly for linearization and MPC.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

__all__ = ["FluidBranch", "Geometry", "blend", "forward_branch", "reverse_branch"]


@dataclass(frozen=True)
class Geometry:
    """Symbols (or numbers) of the converter's fluid geometry and loss coefficients."""

    rho: ca.SX
    A: ca.SX
    r_p: ca.SX
    r_t: ca.SX
    r_s: ca.SX
    alpha_p: ca.SX
    alpha_t: ca.SX
    alpha_s: ca.SX
    alpha_p_in: ca.SX
    alpha_t_in: ca.SX
    alpha_s_in: ca.SX
    C_sh_p: ca.SX
    C_sh_t: ca.SX
    C_sh_s: ca.SX
    C_f: ca.SX
    friction: str = "deur"  # "deur": F = V², "hrovat_tobler": F = V² Σ sec² α
    reverse_angles: str = "physical"  # "physical" | "thesis"


@dataclass(frozen=True)
class FluidBranch:
    """Fluid torques on the elements' blades, flow-equation right side and loss."""

    T_p: ca.SX
    T_t: ca.SX
    T_s: ca.SX
    H: ca.SX
    P_L: ca.SX


def _friction(g: Geometry, V: ca.SX) -> ca.SX:
    if g.friction == "deur":
        return V**2
    sec2 = sum(1.0 / ca.cos(a) ** 2 for a in (g.alpha_p, g.alpha_t, g.alpha_s))
    return V**2 * sec2


def _loss(g: Geometry, v_p: ca.SX, v_t: ca.SX, v_s: ca.SX, V: ca.SX) -> ca.SX:
    return (
        0.5
        * g.rho
        * (g.C_sh_p * v_p**2 + g.C_sh_t * v_t**2 + g.C_sh_s * v_s**2 + g.C_f * _friction(g, V))
    )


def forward_branch(g: Geometry, w_p: ca.SX, w_t: ca.SX, w_s: ca.SX, Q: ca.SX) -> FluidBranch:
    """Forward-flow formulas (thesis 3.1–3.4 with Hrovat–Tobler losses), any sign of Q."""
    V = Q / g.A
    L_p = g.r_p**2 * w_p + g.r_p * V * ca.tan(g.alpha_p)
    L_t = g.r_t**2 * w_t + g.r_t * V * ca.tan(g.alpha_t)
    L_s = g.r_s**2 * w_s + g.r_s * V * ca.tan(g.alpha_s)
    # shock velocities at the pump, turbine and stator inlets
    v_p = g.r_s * (w_s - w_p) + V * (ca.tan(g.alpha_s) - ca.tan(g.alpha_p_in))
    v_t = g.r_p * (w_p - w_t) + V * (ca.tan(g.alpha_p) - ca.tan(g.alpha_t_in))
    v_s = g.r_t * (w_t - w_s) + V * (ca.tan(g.alpha_t) - ca.tan(g.alpha_s_in))
    P_L = _loss(g, v_p, v_t, v_s, V)
    H = g.rho * (w_p * (L_p - L_s) + w_t * (L_t - L_p) + w_s * (L_s - L_t)) - P_L
    rq = g.rho * Q
    return FluidBranch(rq * (L_p - L_s), rq * (L_t - L_p), rq * (L_s - L_t), H, P_L)


def reverse_branch(g: Geometry, w_p: ca.SX, w_t: ca.SX, w_s: ca.SX, Q: ca.SX) -> FluidBranch:
    """Reverse-flow formulas (energy-consistent replacement of thesis 3.6–3.9)."""
    V = Q / g.A
    if g.reverse_angles == "physical":  # the same blades run backwards
        b_p, b_t, b_s = g.alpha_p_in, g.alpha_t_in, g.alpha_s_in
        i_p, i_t, i_s = g.alpha_p, g.alpha_t, g.alpha_s
    else:  # thesis 3.6–3.8: the forward exit angle at the reverse exit
        b_p, b_t, b_s = g.alpha_p, g.alpha_t, g.alpha_s
        i_p, i_t, i_s = g.alpha_p_in, g.alpha_t_in, g.alpha_s_in
    L_p = g.r_s**2 * w_p + g.r_s * V * ca.tan(b_p)  # leaves the pump at r_s
    L_s = g.r_t**2 * w_s + g.r_t * V * ca.tan(b_s)  # leaves the stator at r_t
    L_t = g.r_p**2 * w_t + g.r_p * V * ca.tan(b_t)  # leaves the turbine at r_p
    # shock: incoming tangential velocity minus blade speed at the inlet radius
    v_p = g.r_p * (w_t - w_p) + V * (ca.tan(b_t) - ca.tan(i_p))
    v_s = g.r_s * (w_p - w_s) + V * (ca.tan(b_p) - ca.tan(i_s))
    v_t = g.r_t * (w_s - w_t) + V * (ca.tan(b_s) - ca.tan(i_t))
    P_L = _loss(g, v_p, v_t, v_s, V)
    H = g.rho * (w_p * (L_t - L_p) + w_s * (L_p - L_s) + w_t * (L_s - L_t)) + P_L
    rq = g.rho * Q
    return FluidBranch(rq * (L_t - L_p), rq * (L_s - L_t), rq * (L_p - L_s), H, P_L)


def blend(fwd: ca.SX, rev: ca.SX, Q: ca.SX, eps: ca.SX | None) -> ca.SX:
    """Join the branches at ``Q = 0``: exactly (``eps=None``) or smoothly.

    The smooth form ``½(F_f + F_r) + ½ s(Q)(F_f − F_r)``, ``s = Q/√(Q² + ε²)``, blends the
    *whole* right sides; smoothing only ``sign(Q)·P_L`` (the obvious choice) leaves a jump
    of the Euler terms at ``Q = 0`` and a spurious pole ``P_L(0)/ε``. Since
    ``F_f − F_r = O(Q)``, the blend's Jacobian stays bounded as ``ε → 0``.
    """
    if eps is None:
        return ca.if_else(Q >= 0, fwd, rev)
    s = Q / ca.sqrt(Q**2 + eps**2)
    return 0.5 * (fwd + rev) + 0.5 * s * (fwd - rev)
