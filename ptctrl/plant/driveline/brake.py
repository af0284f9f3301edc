"""Coulomb disc brake between a wheel shaft and the chassis (thesis eqs. 5.4–5.6)."""

from __future__ import annotations

import casadi as ca

from ptctrl.plant.component import Component, Equations, Mode, Parameter

__all__ = ["DiscBrake"]


class DiscBrake(Component):
    """Friction brake on ``flange``, reacting on the chassis; holds the car at rest.

    Torque capacity ``C_geo · mu · F_n`` with ``C_geo = n_faces/2 · (r_inner + r_outer)``
    (eq. 5.5) and ``F_n = F_n_max · command`` (eq. 5.6; ``command`` ∈ [0, 1] is the
    driver's normalised pedal, clipped). Mode ``state``: ``"slip_forward"`` /
    ``"slip_backward"`` (``τ = ∓capacity`` opposes the wheel's rotation) and ``"stuck"``
    (the wheel is held, ``w = 0``; the holding torque is whatever the rest of the plant
    needs, while it stays within the static capacity ``mu_static_ratio · capacity``). The
    stuck mode is what holds a car on a grade: a regularised ``tanh(w/w₀)`` law would creep.
    """

    mu = Parameter("1", default=0.4, positive=True, doc="pad friction coefficient")
    mu_static_ratio = Parameter("1", default=1.1, lower=1.0, doc="static / kinetic friction")
    r_inner = Parameter("m", default=0.09, positive=True, doc="inner friction radius")
    r_outer = Parameter("m", default=0.14, positive=True, doc="outer friction radius")
    n_faces = Parameter(
        "1",
        default=8.0,
        positive=True,
        doc="friction interfaces (4 discs × 2 pads for the lumped axle)",
    )
    F_n_max = Parameter("N", default=2.0e4, positive=True, doc="clamp force at full pedal")

    def __init__(self, name: str, *, initial: str = "stuck") -> None:
        super().__init__(name)
        self.add_mode(Mode("state", ("stuck", "slip_forward", "slip_backward"), initial))
        self.flange = self.add_flange("flange")
        self.command = self.add_input("command", "1")
        self.tau = self.add_algebraic("tau", "N*m", doc="brake torque on the wheel")

    def capacity(self) -> ca.SX:
        """Kinetic capacity [N·m] at the current command."""
        c_geo = 0.5 * self.n_faces * (self.r_inner + self.r_outer)
        command = ca.fmin(ca.fmax(self.command.sym, 0.0), 1.0)
        return c_geo * self.mu * self.F_n_max * command

    def equations(self, eq: Equations) -> None:
        w, tau = self.flange.w, self.tau.sym
        cap = self.capacity()
        eq.add(self.flange.tau + tau)  # the brake puts tau on the wheel
        state = eq.modes["state"]
        if state == "stuck":
            eq.ground(w)
            eq.guard(self.mu_static_ratio * cap + tau, "state", "slip_forward")
            eq.guard(self.mu_static_ratio * cap - tau, "state", "slip_backward")
        elif state == "slip_forward":
            eq.add(tau + cap)
            eq.guard(w, "state", "stuck")
        else:
            eq.add(tau - cap)
            eq.guard(-w, "state", "stuck")
        eq.energy(dissipated=-tau * w)
