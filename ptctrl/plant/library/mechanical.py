"""Rotational mechanics: housing, inertia, ideal gear, compliant shaft, bearing friction.

Sign convention: ``flange.tau`` is the torque acting on the component through that
flange (see :mod:`ptctrl.plant.connectors`).
"""

from __future__ import annotations

import casadi as ca

from ptctrl.plant.component import Component, Equations, Mode, Parameter
from ptctrl.plant.connectors import Flange

__all__ = [
    "BearingFriction",
    "Fixed",
    "IdealGear",
    "Inertia",
    "SpringDamper",
    "drive_torque",
    "faded_efficiency",
    "gear_pair",
]


class Fixed(Component):
    """Housing: holds its flange at zero speed and takes any reaction torque."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")

    def equations(self, eq: Equations) -> None:
        eq.ground(self.flange.w)


class Inertia(Component):
    """Rigid rotating body: ``J ẇ = τ_a + τ_b``.

    ``flange_b`` is optional (a free shaft end carries no torque).
    """

    J = Parameter("kg*m^2", default=1.0, positive=True, doc="moment of inertia")

    def __init__(self, name: str, *, w_start: float = 0.0) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b", optional=True)
        self.w = self.add_state("w", "rad/s", start=w_start, motion=True, doc="speed")

    def equations(self, eq: Equations) -> None:
        w = self.w.sym
        eq.rigid(self.flange_a.w, w)
        eq.rigid(self.flange_b.w, w)
        eq.add(self.J * eq.der(w) - self.flange_a.tau - self.flange_b.tau)
        eq.energy(kinetic=0.5 * self.J * w**2)


class IdealGear(Component):
    """Rigid gear pair ``w_a = ratio · w_b`` with direction-dependent efficiency.

    Power flowing from ``flange_a`` to ``flange_b`` (mode ``forward``) leaves
    ``efficiency_forward`` of it at ``flange_b``: ``τ_b = -η_f · ratio · τ_a``; power
    flowing back (mode ``reverse``) gives ``τ_a = -η_r · τ_b / ratio``. The mode follows
    the sign of the power entering at ``flange_a``, judged by the input torque in the
    direction of rotation with a hysteresis ``torque_band`` and faded out below ``w_band``
    (at a standstill the power is zero in both directions: the mode must not chatter).
    With both efficiencies 1 the gear is lossless in either mode.
    """

    ratio = Parameter("1", default=1.0, doc="speed ratio w_a / w_b")
    efficiency_forward = Parameter(
        "1",
        default=1.0,
        lower=0.0,
        upper=1.0,
        positive=True,
        doc="efficiency for power flowing a -> b",
    )
    efficiency_reverse = Parameter(
        "1",
        default=1.0,
        lower=0.0,
        upper=1.0,
        positive=True,
        doc="efficiency for power flowing b -> a",
    )
    torque_band = Parameter(
        "N*m",
        default=0.5,
        positive=True,
        doc="power-flow hysteresis: the input torque must reverse by more to switch",
    )
    w_band = Parameter(
        "rad/s", default=1.0, positive=True, doc="speed below which the direction is kept"
    )
    modes_declared = (Mode("power_flow", ("forward", "reverse"), "forward"),)

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        gear_pair(
            eq,
            a,
            b,
            self.ratio,
            self.efficiency_forward,
            self.efficiency_reverse,
            self.torque_band,
            self.w_band,
        )
        eq.energy(dissipated=a.tau * a.w + b.tau * b.w)


def gear_pair(
    eq: Equations,
    a: Flange,
    b: Flange,
    ratio: ca.SX,
    efficiency_forward: ca.SX,
    efficiency_reverse: ca.SX,
    torque_band: ca.SX,
    w_band: ca.SX,
) -> None:
    """Equations of a rigid gear pair ``w_a = ratio · w_b`` in its ``power_flow`` mode.

    Mode ``forward`` (power in at ``a``): ``τ_b = −η_f·ratio·τ_a``; ``reverse``:
    ``τ_a = −η_r·τ_b/ratio``. The guards switch on the input torque in the direction of
    rotation (:func:`drive_torque`) with the hysteresis ``torque_band``; the efficiencies
    are faded to 1 below ``w_band`` (:func:`faded_efficiency`). Shared by
    :class:`IdealGear` and an engaged gear of the automatic gearbox.

    Parameters
    ----------
    eq
        The component's equations (its modes must declare ``power_flow``).
    a, b
        Input and output flange.
    ratio, efficiency_forward, efficiency_reverse, torque_band, w_band
        The gear's parameters (symbols or expressions).
    """
    eq.rigid(a.w, b.w, ratio)
    if eq.modes["power_flow"] == "forward":
        eq.add(b.tau + faded_efficiency(efficiency_forward, a, w_band) * ratio * a.tau)
        eq.guard(drive_torque(a, w_band) + torque_band, "power_flow", "reverse")
    else:
        eq.add(a.tau + faded_efficiency(efficiency_reverse, a, w_band) * b.tau / ratio)
        eq.guard(torque_band - drive_torque(a, w_band), "power_flow", "forward")


def drive_torque(a: Flange, w_band: ca.SX) -> ca.SX:
    """Input torque in the direction of rotation, faded out below ``w_band``: positive
    while the input drives. At a standstill the power is zero either way, so the
    direction is kept there instead of chattering with every speed oscillation."""
    return a.tau * a.w / ca.sqrt(a.w**2 + w_band**2)


def faded_efficiency(efficiency: ca.SX, a: Flange, w_band: ca.SX) -> ca.SX:
    """Efficiency faded to 1 below ``w_band``: the loss power ``(1 − η)·P`` vanishes at
    a standstill anyway, and a torque ratio that jumps between ``η·n`` and ``n/η`` as
    the (zero) power changes sign would make a car held at rest in gear chatter."""
    fade = a.w**2 / (a.w**2 + w_band**2)
    return 1 - (1 - efficiency) * fade


class SpringDamper(Component):
    """Torsional spring and damper in parallel; relative angle ``phi_rel`` is a state.

    The shaft torque ``τ = c · φ_rel + d · (w_b − w_a)`` enters the shaft at ``flange_b``
    (``flange_b.tau = τ``, so it pulls the body there back) and ``flange_a.tau = −τ``,
    with ``φ̇_rel = w_b − w_a``. Relative (not absolute) angles keep the state bounded in
    vehicle runs (Modelica's ``PartialCompliantWithRelativeStates``).
    """

    c = Parameter("N*m/rad", default=1e4, lower=0.0, doc="torsional stiffness")
    d = Parameter("N*m*s/rad", default=0.0, lower=0.0, doc="torsional damping")

    def __init__(self, name: str, *, phi_start: float = 0.0) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.phi_rel = self.add_state(
            "phi_rel", "rad", start=phi_start, doc="angle of flange_b relative to flange_a"
        )
        self.tau = self.add_algebraic("tau", "N*m", doc="shaft torque, = flange_b.tau")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        w_rel = b.w - a.w
        eq.add(eq.der(self.phi_rel.sym) - w_rel)
        eq.add(self.tau.sym - (self.c * self.phi_rel.sym + self.d * w_rel))
        eq.add(b.tau - self.tau.sym, a.tau + self.tau.sym)
        eq.energy(potential=0.5 * self.c * self.phi_rel.sym**2, dissipated=self.d * w_rel**2)


class BearingFriction(Component):
    """Bearing between a shaft (``flange``) and the housing: viscous plus Coulomb drag.

    ``τ = −(d · w + τ_c · tanh(w / w_reg))`` on the shaft. The Coulomb part is
    regularised over ``w_reg`` (a smooth, differentiable law for linearization and MPC;
    use :class:`~ptctrl.plant.library.clutches.FrictionClutch` for true stick-slip).
    """

    d = Parameter("N*m*s/rad", default=0.0, lower=0.0, doc="viscous coefficient")
    tau_coulomb = Parameter("N*m", default=0.0, lower=0.0, doc="Coulomb friction torque")
    w_reg = Parameter("rad/s", default=0.1, positive=True, doc="regularisation speed")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")

    def equations(self, eq: Equations) -> None:
        w = self.flange.w
        drag = self.d * w + self.tau_coulomb * ca.tanh(w / self.w_reg)
        eq.add(self.flange.tau - drag)
        eq.energy(dissipated=drag * w)
