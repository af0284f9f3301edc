"""Longitudinal vehicle dynamics (thesis eqs. 5.10–5.13)."""

from __future__ import annotations

import casadi as ca

from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["Vehicle"]


class Vehicle(Component):
    """Chassis mass on a road of grade ``grade`` [rad] in a wind ``wind`` [m/s] (inputs).

    ``m v̇ = F_x − F_roll − F_aero − F_grav`` (5.13) with ``F_grav = m g sin α`` (5.10),
    ``F_roll = c_r m g cos α · tanh(v/v_r)`` (5.11, its sign smoothed through standstill
    so rolling resistance never pushes), ``F_aero = ½ c_d ρ A |v − v_w|(v − v_w)`` (5.12;
    ``wind`` is the air speed along the direction of travel, a head wind is negative).
    ``F_x`` is what the tires push through ``flange`` (connect one or more tires). States:
    speed ``v`` [m/s], distance ``s`` [m] and height gained ``h`` [m] (``ḣ = v sin α``), so
    the work against gravity is stored as potential energy ``m g h``.
    """

    m = Parameter("kg", default=1417.0, positive=True, doc="vehicle mass (Tables 3.4, 5.1)")
    c_d = Parameter("1", default=0.35, lower=0.0, doc="drag coefficient")
    A_front = Parameter("m^2", default=2.58, positive=True, doc="frontal area")
    rho_air = Parameter("kg/m^3", default=1.2, positive=True, doc="air density")
    c_r = Parameter("1", default=0.012, lower=0.0, doc="rolling resistance coefficient")
    g = Parameter("m/s^2", default=9.81, positive=True, doc="gravitational acceleration")
    v_r = Parameter("m/s", default=0.05, positive=True, doc="rolling-resistance sign smoothing")

    def __init__(self, name: str, *, v_start: float = 0.0) -> None:
        super().__init__(name)
        self.flange = self.add_tflange("flange")
        self.grade = self.add_input("grade", "rad")
        self.wind = self.add_input("wind", "m/s")
        self.v = self.add_state("v", "m/s", start=v_start, motion=True, doc="speed")
        self.s = self.add_state("s", "m", doc="distance travelled")
        self.h = self.add_state("h", "m", doc="height gained")
        self.F_roll = self.add_algebraic("F_roll", "N", doc="rolling resistance")
        self.F_aero = self.add_algebraic("F_aero", "N", doc="aerodynamic drag")
        self.F_grav = self.add_algebraic("F_grav", "N", doc="grade force")
        self.acceleration = self.add_algebraic("a", "m/s^2", doc="acceleration")

    def equations(self, eq: Equations) -> None:
        v, alpha = self.v.sym, self.grade.sym
        v_air = v - self.wind.sym
        eq.rigid(self.flange.v, v)
        eq.add(
            self.F_roll.sym - self.c_r * self.m * self.g * ca.cos(alpha) * ca.tanh(v / self.v_r),
            self.F_aero.sym
            - 0.5 * self.c_d * self.rho_air * self.A_front * ca.sqrt(v_air**2 + 1e-6) * v_air,
            self.F_grav.sym - self.m * self.g * ca.sin(alpha),
        )
        net = self.flange.f - self.F_roll.sym - self.F_aero.sym - self.F_grav.sym
        eq.add(self.m * eq.der(v) - net, self.acceleration.sym - eq.der(v))
        eq.add(eq.der(self.s.sym) - v, eq.der(self.h.sym) - v * ca.sin(alpha))
        eq.energy(
            kinetic=0.5 * self.m * v**2,
            potential=self.m * self.g * self.h.sym,
            dissipated=(self.F_roll.sym + self.F_aero.sym) * v,
        )
