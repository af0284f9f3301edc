"""Ideal sources driven by real input signals."""

from __future__ import annotations

from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["ForceSource", "SpeedSource", "TorqueSource"]


class TorqueSource(Component):
    """Applies the input torque ``tau`` [N·m] to the shaft connected at ``flange``.

    The reaction goes to the housing (``flange`` only). The source itself therefore sees
    ``flange.tau = −tau``.
    """

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.tau = self.add_input("tau", "N*m")

    def equations(self, eq: Equations) -> None:
        eq.add(self.flange.tau + self.tau.sym)
        eq.energy(supplied=self.tau.sym * self.flange.w)


class SpeedSource(Component):
    """Drives ``flange`` at the input speed ``w_ref`` [rad/s] through a first-order lag.

    ``T ẇ = w_ref − w``: the lag (time constant ``T``, as Modelica's ``exact=false``) keeps
    accelerations finite when the source drives inertias, so the assembled plant needs no
    derivative of the input. Make ``T`` small against the plant's time constants.
    """

    T = Parameter("s", default=1e-3, positive=True, doc="speed-following time constant")

    def __init__(self, name: str, *, w_start: float = 0.0) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.w_ref = self.add_input("w_ref", "rad/s")
        self.w = self.add_state(
            "w", "rad/s", start=w_start, motion=True, doc="speed imposed on the flange"
        )

    def equations(self, eq: Equations) -> None:
        eq.rigid(self.flange.w, self.w.sym)
        eq.add(self.T * eq.der(self.w.sym) - (self.w_ref.sym - self.w.sym))
        eq.energy(supplied=-self.flange.tau * self.flange.w)


class ForceSource(Component):
    """Applies the input force ``f`` [N] to the body connected at ``flange``."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_tflange("flange")
        self.f = self.add_input("f", "N")

    def equations(self, eq: Equations) -> None:
        eq.add(self.flange.f + self.f.sym)
        eq.energy(supplied=self.f.sym * self.flange.v)
