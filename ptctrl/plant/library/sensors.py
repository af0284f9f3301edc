"""Ideal rotational sensors: speed, torque and power as real outputs.

Sensors are massless and lossless: a speed sensor puts no torque on its node, torque and
power sensors are rigid links passing the torque through unchanged.

Sign convention: ``flange.tau`` is the torque acting on the component through that
flange (see :mod:`ptctrl.plant.connectors`).
"""

from __future__ import annotations

from ptctrl.plant.component import Component, Equations

__all__ = ["PowerSensor", "SpeedSensor", "TorqueSensor"]


class SpeedSensor(Component):
    """Measures the speed of the shaft at ``flange``: output ``w`` [rad/s].

    ``flange.tau = 0``: the sensor does not load its node. Declares zero dissipated power.
    """

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.w = self.add_output("w", "rad/s")

    def equations(self, eq: Equations) -> None:
        eq.add(self.flange.tau)
        eq.output(self.w, self.flange.w)
        eq.energy(dissipated=self.flange.tau * self.flange.w)


class TorqueSensor(Component):
    """Measures the torque passed from ``flange_a`` to ``flange_b``: output ``tau`` [N·m].

    Mounted in series: ``w_a = w_b`` (rigid), ``flange_a.tau + flange_b.tau = 0`` and
    ``tau = flange_a.tau``, positive when the a-side shaft drives the b-side shaft
    forwards. Declares zero dissipated power.
    """

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.tau = self.add_output("tau", "N*m")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        eq.rigid(a.w, b.w)
        eq.add(a.tau + b.tau)
        eq.output(self.tau, a.tau)
        eq.energy(dissipated=a.tau * a.w + b.tau * b.w)


class PowerSensor(Component):
    """Measures the power passed from ``flange_a`` to ``flange_b``: output ``power`` [W].

    Mounted in series like :class:`TorqueSensor`: ``w_a = w_b``,
    ``flange_a.tau + flange_b.tau = 0``, ``power = flange_a.tau · w_a``. Declares zero
    dissipated power.
    """

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.power = self.add_output("power", "W")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        eq.rigid(a.w, b.w)
        eq.add(a.tau + b.tau)
        eq.output(self.power, a.tau * a.w)
        eq.energy(dissipated=a.tau * a.w + b.tau * b.w)
