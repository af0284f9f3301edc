"""The hydrodynamic torque converter as an acausal component (thesis Chapter 3)."""

from __future__ import annotations

import math
from typing import TypedDict

import casadi as ca

from ptctrl.errors import AssemblyError
from ptctrl.plant.component import Component, Equations, Mode, Parameter
from ptctrl.plant.converter.hydrodynamics import Geometry, blend, forward_branch, reverse_branch
from ptctrl.units import deg_to_rad

__all__ = ["TorqueConverter"]


class _Bounds(TypedDict):
    lower: float
    upper: float


_ANGLE: _Bounds = {"lower": -0.499 * math.pi, "upper": 0.499 * math.pi}


def _softplus(x: ca.SX) -> ca.SX:
    return ca.fmax(x, 0) + ca.log(1 + ca.exp(-ca.fabs(x)))


class TorqueConverter(Component):
    """Three-element torque converter (Hrovat–Tobler), pump and turbine flanges.

    States ``w_p``, ``w_t``, ``w_s`` [rad/s] (pump, turbine, stator) and ``Q`` [m³/s], in
    mass-matrix form ``M ẋ = F(x, τ)`` with

    ``M = [[I_p, 0, 0, ρS_p], [0, I_t, 0, ρS_t], [0, 0, I_s, ρS_s], [ρS_p, ρS_t, ρS_s, ρL_f/A]]``

    and the fluid torques and flow head of :mod:`~ptctrl.plant.converter.hydrodynamics`
    (forward flow: thesis 3.1–3.4 plus Hrovat–Tobler shock/friction losses; reverse flow: the
    energy-consistent form that replaces 3.6–3.9). ``pump.tau`` and ``turbine.tau`` are the
    shaft torques acting on the converter (``τ_t < 0`` when the turbine drives a load).

    Modes (``variant="hybrid"``, for simulation):

    ``stator``: ``locked`` (``w_s = 0``; the one-way clutch reaction ``tau_s >= 0`` holds the
    stator against the fluid) or ``free`` (``tau_s = 0``, ``w_s >= 0``). The clutch frees when
    ``tau_s < -tau_threshold`` and locks when ``w_s`` reaches zero, so the stator never turns
    backwards. (The thesis's switch 3.5 frees at ``tau_s < 0.1 N·m``; freeing above zero would
    release a stator that the fluid still pushes backwards, so here the 0.1 N·m is a release
    band below zero. Without a band, a stator hovering at the coupling point has no
    consistent mode: locked, its reaction is a round-off below zero; free, it would start
    turning backwards.)

    ``lockup`` (only with ``lockup=True``): ``open`` (commanded; no torque), ``slip_forward``
    / ``slip_backward`` (friction torque ``±capacity`` from pump to turbine) or ``locked``
    (pump and turbine rigidly joined; the assembler merges their inertias). The input
    ``lockup_capacity`` [N·m] is the commanded clutch capacity. Engage with a mode command to
    ``slip_forward``; the guards do the rest.

    ``variant="smooth"`` (for linearization and MPC) has no modes: the one-way clutch is a
    one-sided regularised damper ``tau_s = d_owc w_reg softplus(-w_s/w_reg)`` and the
    lock-up clutch ``capacity · tanh((w_p − w_t)/w_reg)``; the flow direction is blended over
    ``Q_eps`` (the hybrid variant switches branches exactly at ``Q = 0``, where they agree).

    Parameters
    ----------
    name
        Component name.
    variant
        ``"hybrid"`` or ``"smooth"``.
    friction
        ``"deur"`` (F = V², Deur et al. 2002, default) or ``"hrovat_tobler"`` (F = V² Σ sec² α).
    reverse_angles
        ``"physical"`` (the same blades run backwards: reverse exit angles are the inlet
        angles; default) or ``"thesis"`` (forward exit angles at the reverse exits, as printed
        in thesis 3.6–3.8).
    lockup
        Include the lock-up clutch and its ``lockup_capacity`` input.
    """

    rho = Parameter("kg/m^3", default=840.0, positive=True, doc="fluid density")
    A = Parameter("m^2", default=0.0097, positive=True, doc="flow area")
    r_p = Parameter("m", default=0.11, positive=True, doc="pump exit radius")
    r_t = Parameter("m", default=0.066, positive=True, doc="turbine exit radius")
    r_s = Parameter("m", default=0.06, positive=True, doc="stator exit radius")
    alpha_p = Parameter("rad", default=0.0, **_ANGLE, doc="pump exit blade angle")
    alpha_t = Parameter("rad", default=deg_to_rad(-59.04), **_ANGLE, doc="turbine exit blade angle")
    alpha_s = Parameter("rad", default=deg_to_rad(65.0), **_ANGLE, doc="stator exit blade angle")
    alpha_p_in = Parameter("rad", default=0.0, **_ANGLE, doc="pump inlet blade angle")
    alpha_t_in = Parameter("rad", default=0.0, **_ANGLE, doc="turbine inlet blade angle")
    alpha_s_in = Parameter("rad", default=0.0, **_ANGLE, doc="stator inlet blade angle")
    I_p = Parameter("kg*m^2", default=0.092, positive=True, doc="pump inertia")
    I_t = Parameter("kg*m^2", default=0.026, positive=True, doc="turbine inertia")
    I_s = Parameter("kg*m^2", default=0.012, positive=True, doc="stator inertia")
    L_f = Parameter("m", default=0.28, positive=True, doc="fluid inertia length")
    S_p = Parameter("m^2", default=-0.001, doc="pump design constant")
    S_t = Parameter("m^2", default=-0.00002, doc="turbine design constant")
    S_s = Parameter("m^2", default=0.002, doc="stator design constant")
    C_sh_p = Parameter("1", default=1.0, lower=0.0, doc="shock loss coefficient, pump inlet")
    C_sh_t = Parameter("1", default=1.0, lower=0.0, doc="shock loss coefficient, turbine inlet")
    C_sh_s = Parameter("1", default=1.0, lower=0.0, doc="shock loss coefficient, stator inlet")
    C_f = Parameter("1", default=0.25, lower=0.0, doc="friction loss coefficient")
    tau_threshold = Parameter(
        "N*m",
        default=0.1,
        lower=0.0,
        doc="one-way clutch release band (frees at tau_s < -threshold)",
    )
    Q_eps = Parameter(
        "m^3/s", default=1e-4, positive=True, doc="flow-direction blend width (smooth variant)"
    )
    d_owc = Parameter(
        "N*m*s/rad",
        default=200.0,
        positive=True,
        doc="regularised one-way clutch damping (smooth variant)",
    )
    w_reg = Parameter(
        "rad/s", default=0.5, positive=True, doc="regularisation speed of the smooth clutches"
    )

    VARIANTS = ("hybrid", "smooth")

    def __init__(
        self,
        name: str,
        *,
        variant: str = "hybrid",
        friction: str = "deur",
        reverse_angles: str = "physical",
        lockup: bool = False,
        w_p_start: float = 0.0,
        w_t_start: float = 0.0,
        Q_start: float = 0.0,
    ) -> None:
        super().__init__(name)
        for option, value, allowed in (
            ("variant", variant, self.VARIANTS),
            ("friction", friction, ("deur", "hrovat_tobler")),
            ("reverse_angles", reverse_angles, ("physical", "thesis")),
        ):
            if value not in allowed:
                raise AssemblyError(f"{name}: {option}={value!r}, expected one of {allowed}")
        self.variant, self.friction, self.reverse_angles = variant, friction, reverse_angles
        self.has_lockup = lockup
        self.pump = self.add_flange("pump")
        self.turbine = self.add_flange("turbine")
        self.w_p = self.add_state("w_p", "rad/s", start=w_p_start, motion=True, doc="pump speed")
        self.w_t = self.add_state("w_t", "rad/s", start=w_t_start, motion=True, doc="turbine speed")
        self.w_s = self.add_state("w_s", "rad/s", motion=True, doc="stator speed")
        self.Q = self.add_state("Q", "m^3/s", start=Q_start, doc="volumetric flow")
        self.tau_s = self.add_algebraic("tau_s", "N*m", doc="one-way clutch torque on stator")
        self.P_loss = self.add_algebraic("P_loss", "W", doc="power dissipated in the fluid")
        if variant == "hybrid":
            self.add_mode(Mode("stator", ("locked", "free"), "locked"))
        if lockup:
            self.lockup_capacity = self.add_input("lockup_capacity", "N*m")
            self.tau_lockup = self.add_algebraic(
                "tau_lockup", "N*m", doc="lock-up torque passed pump -> turbine"
            )
            if variant == "hybrid":
                self.add_mode(
                    Mode("lockup", ("open", "slip_forward", "slip_backward", "locked"), "open")
                )

    def geometry(self) -> Geometry:
        """The fluid geometry as parameter symbols."""
        return Geometry(
            self.rho,
            self.A,
            self.r_p,
            self.r_t,
            self.r_s,
            self.alpha_p,
            self.alpha_t,
            self.alpha_s,
            self.alpha_p_in,
            self.alpha_t_in,
            self.alpha_s_in,
            self.C_sh_p,
            self.C_sh_t,
            self.C_sh_s,
            self.C_f,
            friction=self.friction,
            reverse_angles=self.reverse_angles,
        )

    def equations(self, eq: Equations) -> None:
        w_p, w_t, w_s, Q = self.w_p.sym, self.w_t.sym, self.w_s.sym, self.Q.sym
        tau_s = self.tau_s.sym
        smooth = self.variant == "smooth"
        eq.rigid(self.pump.w, w_p)
        eq.rigid(self.turbine.w, w_t)

        g = self.geometry()
        fwd, rev = forward_branch(g, w_p, w_t, w_s, Q), reverse_branch(g, w_p, w_t, w_s, Q)
        eps = self.Q_eps if smooth else None
        T_p = blend(fwd.T_p, rev.T_p, Q, eps)
        T_t = blend(fwd.T_t, rev.T_t, Q, eps)
        T_s = blend(fwd.T_s, rev.T_s, Q, eps)
        H = blend(fwd.H, rev.H, Q, eps)

        tau_lu = self._lockup(eq, smooth) if self.has_lockup else 0.0
        rho = self.rho
        d = eq.der
        eq.add(
            self.I_p * d(w_p) + rho * self.S_p * d(Q) - (self.pump.tau - T_p - tau_lu),
            self.I_t * d(w_t) + rho * self.S_t * d(Q) - (self.turbine.tau - T_t + tau_lu),
            self.I_s * d(w_s) + rho * self.S_s * d(Q) - (tau_s - T_s),
            rho * (self.S_p * d(w_p) + self.S_t * d(w_t) + self.S_s * d(w_s))
            + rho * self.L_f / self.A * d(Q)
            - H,
        )
        if smooth:
            eq.add(tau_s - self.d_owc * self.w_reg * _softplus(-w_s / self.w_reg))
        elif eq.modes["stator"] == "locked":
            eq.ground(w_s)
            eq.guard(tau_s + self.tau_threshold, "stator", "free")
        else:
            eq.add(tau_s)
            eq.guard(w_s, "stator", "locked")

        dissipated = w_p * T_p + w_t * T_t + w_s * T_s - Q * H - tau_s * w_s
        dissipated = dissipated + tau_lu * (w_p - w_t)
        eq.add(self.P_loss.sym - dissipated)
        eq.energy(
            kinetic=0.5 * (self.I_p * w_p**2 + self.I_t * w_t**2 + self.I_s * w_s**2)
            + rho * Q * (self.S_p * w_p + self.S_t * w_t + self.S_s * w_s)
            + 0.5 * rho * self.L_f / self.A * Q**2,
            dissipated=self.P_loss.sym,
        )

    def _lockup(self, eq: Equations, smooth: bool) -> ca.SX:
        tau = self.tau_lockup.sym
        cap = ca.fmax(self.lockup_capacity.sym, 0)
        slip = self.w_p.sym - self.w_t.sym
        if smooth:
            eq.add(tau - cap * ca.tanh(slip / self.w_reg))
            return tau
        mode = eq.modes["lockup"]
        if mode == "open":
            eq.add(tau)
        elif mode == "slip_forward":
            eq.add(tau - cap)
            eq.guard(slip, "lockup", "locked")
        elif mode == "slip_backward":
            eq.add(tau + cap)
            eq.guard(-slip, "lockup", "locked")
        else:
            eq.rigid(self.w_t.sym, self.w_p.sym)
            eq.guard(cap - tau, "lockup", "slip_forward")
            eq.guard(cap + tau, "lockup", "slip_backward")
        return tau
