"""Translational mechanics: ground, mass, damper and the wheel that links them to shafts.

Translational flanges carry velocity ``v`` [m/s] across and force ``f`` [N] through;
``flange.f`` is the force acting on the component through that flange, positive in the
direction of positive velocity (see :mod:`ptctrl.plant.connectors`).
"""

from __future__ import annotations

from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["FixedT", "IdealRollingWheel", "LinearDamperT", "Mass"]


class FixedT(Component):
    """Translational ground: holds ``flange`` at zero velocity and takes any reaction force."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_tflange("flange")

    def equations(self, eq: Equations) -> None:
        eq.ground(self.flange.v)


class Mass(Component):
    """Rigid sliding mass: ``m · v̇ = f_a + f_b``.

    ``v`` [m/s] is a motion state (merged with rigidly linked speeds by the assembler);
    ``flange_b`` is optional (a free end carries no force). Kinetic energy ``½ m v²``.

    Parameters
    ----------
    name
        Component name.
    v_start
        Start velocity [m/s].
    """

    m = Parameter("kg", default=1.0, positive=True, doc="mass")

    def __init__(self, name: str, *, v_start: float = 0.0) -> None:
        super().__init__(name)
        self.flange_a = self.add_tflange("flange_a")
        self.flange_b = self.add_tflange("flange_b", optional=True)
        self.v = self.add_state("v", "m/s", start=v_start, motion=True, doc="velocity")

    def equations(self, eq: Equations) -> None:
        v = self.v.sym
        eq.rigid(self.flange_a.v, v)
        eq.rigid(self.flange_b.v, v)
        eq.add(self.m * eq.der(v) - self.flange_a.f - self.flange_b.f)
        eq.energy(kinetic=0.5 * self.m * v**2)


class LinearDamperT(Component):
    """Linear translational damper between ``flange_a`` and ``flange_b``.

    ``f = d · (v_b - v_a)`` [N] is the force the damper exerts on the a-side body
    (``flange_a.f = -f``), and ``-f`` on the b-side body (``flange_b.f = f``): it
    opposes the relative velocity. Dissipated power ``d · (v_b - v_a)²``.
    """

    d = Parameter("N*s/m", default=0.0, lower=0.0, doc="damping coefficient")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_tflange("flange_a")
        self.flange_b = self.add_tflange("flange_b")
        self.f = self.add_algebraic("f", "N", doc="damper force d*(v_b - v_a)")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        v_rel = b.v - a.v
        eq.add(self.f.sym - self.d * v_rel)
        eq.add(b.f - self.f.sym, a.f + self.f.sym)
        eq.energy(dissipated=self.d * v_rel**2)


class IdealRollingWheel(Component):
    """Wheel rolling without slip: links the shaft ``flange`` to the road ``flange_t``.

    ``v = r · w`` (a rigid link: the wheel shaft and the vehicle mass share one motion
    state) and, power-consistently (``flange.tau · w + flange_t.f · v = 0``),
    ``flange.tau = -r · flange_t.f``. Massless and lossless (declares zero dissipated
    power); put the wheel inertia in an :class:`~ptctrl.plant.library.mechanical.Inertia`.
    """

    r = Parameter("m", default=0.3, positive=True, doc="rolling radius")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.flange_t = self.add_tflange("flange_t")

    def equations(self, eq: Equations) -> None:
        rot, tr = self.flange, self.flange_t
        eq.rigid(tr.v, rot.w, self.r)
        eq.add(rot.tau + self.r * tr.f)
        eq.energy(dissipated=rot.tau * rot.w + tr.f * tr.v)
