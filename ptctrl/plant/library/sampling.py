"""Event-driven signal blocks: the triggered sampler of thesis eq. 5.1."""

from __future__ import annotations

import math

from ptctrl.plant.component import Component, Equations, Mode, Parameter

__all__ = ["TriggeredSampler"]


class TriggeredSampler(Component):
    """Samples ``u`` and holds it each time ``angle`` passes the next multiple of ``period``.

    With ``angle`` the crank angle and ``period = 4π`` (720°), the sample time is the
    engine cycle time ``Δt = 120/n`` (eq. 5.1) at whatever speed the engine runs: the
    speed a cycle's combustion model sees is latched at the cycle start while the crank
    itself keeps accelerating. Output ``y`` (a state held between samples); ``next`` is the
    angle of the next sample. The mode alternates ``even``/``odd`` at every sample; each
    switch resets ``y := u`` and ``next := next + period`` (``Equations.reset``).
    """

    period = Parameter("rad", default=4 * math.pi, positive=True, doc="angle between samples")

    def __init__(self, name: str, *, first: float = 4 * math.pi, y_start: float = 0.0) -> None:
        super().__init__(name)
        self.add_mode(Mode("phase", ("even", "odd"), "even"))
        self.angle = self.add_input("angle", "rad")
        self.u = self.add_input("u", "1")
        self.y = self.add_output("y", "1")
        self.held = self.add_state("held", "1", start=y_start, doc="sampled value")
        self.next = self.add_state("next", "rad", start=first, doc="angle of the next sample")

    def equations(self, eq: Equations) -> None:
        eq.add(eq.der(self.held.sym), eq.der(self.next.sym))
        eq.output(self.y, self.held.sym)
        other = "odd" if eq.modes["phase"] == "even" else "even"
        eq.guard(self.next.sym - self.angle.sym, "phase", other)
        eq.reset("phase", self.held, self.u.sym)
        eq.reset("phase", self.next, self.next.sym + self.period)
