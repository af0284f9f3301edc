"""Longitudinal tire: linear-saturation slip force with relaxation (thesis eqs. 5.7–5.9)."""

from __future__ import annotations

import casadi as ca

from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["Tire"]


def _log_cosh(x: ca.SX) -> ca.SX:
    """``log(cosh(x))`` without overflow."""
    ax = ca.fabs(x)
    return ax + ca.log(1 + ca.exp(-2 * ax)) - ca.log(2.0)


class Tire(Component):
    """Tire between a wheel (``flange``) and the chassis (``flange_t``).

    The slip of eq. 5.9, ``ζ = (r w − v)/max(|r w|, |v|)``, is singular at standstill. This
    tire therefore carries the contact-patch deflection ``δ`` [m] as a state (a relaxation
    length model, Pacejka §7; Bernard & Clover 1995):

    ``δ̇ = (r w − v) − |v|·δ/σ``,   ``ζ = δ/σ``,

    which at speed settles to ``ζ = (r w − v)/|v|`` (eq. 5.9 for small slip) and at
    standstill becomes a stiff spring, so a braked car holds on a grade without creeping.
    Force (eq. 5.8 with its saturated branch corrected to ``F_z μ sign(ζ)`` and made smooth):

    ``F_x = F_z · μ · tanh(ζ/ζ₀)``  (initial slope ``F_z μ/ζ₀`` as in 5.8),

    plus a low-speed damper ``d₀ (r w − v) v_d²/(v_d² + v²)`` that damps the standstill
    spring and fades out above ``v_d``. ``flange.tau = r F`` (eq. 5.7's ``F_x r``; the
    wheel inertia is a separate Inertia), ``flange_t.f = −F`` (the tire pushes the body).
    Rolling resistance is in :class:`~ptctrl.plant.driveline.vehicle.Vehicle`.
    """

    r = Parameter("m", default=0.3, positive=True, doc="rolling radius (Tables 3.4, 5.1)")
    F_z = Parameter(
        "N", default=1417 * 9.81, positive=True, doc="normal load carried by this (lumped) tire"
    )
    mu = Parameter("1", default=1.0, positive=True, doc="peak friction F_x0/F_z0")
    zeta0 = Parameter("1", default=0.1, positive=True, doc="slip at peak force (Table 5.1)")
    sigma = Parameter("m", default=0.25, positive=True, doc="relaxation length")
    d0 = Parameter("N*s/m", default=2.0e4, lower=0.0, doc="low-speed damping")
    v_d = Parameter("m/s", default=0.5, positive=True, doc="speed above which d0 fades")
    v_eps = Parameter("m/s", default=1e-3, positive=True, doc="smoothing of |v|")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.flange_t = self.add_tflange("flange_t")
        self.delta = self.add_state("delta", "m", doc="contact-patch deflection")
        self.force = self.add_algebraic("force", "N", doc="longitudinal force on the road")
        self.slip = self.add_algebraic("slip", "1", doc="slip ratio delta/sigma")

    def equations(self, eq: Equations) -> None:
        w, v, delta = self.flange.w, self.flange_t.v, self.delta.sym
        v_slip = self.r * w - v
        speed = ca.sqrt(v**2 + self.v_eps**2) - self.v_eps
        x = delta / (self.sigma * self.zeta0)
        f_elastic = self.F_z * self.mu * ca.tanh(x)
        f_damp = self.d0 * v_slip * self.v_d**2 / (self.v_d**2 + v**2)
        force = self.force.sym
        eq.add(eq.der(delta) - (v_slip - speed * delta / self.sigma))
        eq.add(force - (f_elastic + f_damp), self.slip.sym - delta / self.sigma)
        eq.add(self.flange.tau - self.r * force, self.flange_t.f + force)
        eq.energy(
            potential=self.F_z * self.mu * self.sigma * self.zeta0 * _log_cosh(x),
            dissipated=f_damp * v_slip + f_elastic * speed * delta / self.sigma,
        )
