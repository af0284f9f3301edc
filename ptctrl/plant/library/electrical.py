"""Electrical machines: the permanent-magnet DC machine of a dynamometer."""

from __future__ import annotations

from ptctrl.errors import AssemblyError
from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["PMDCMotor"]


class PMDCMotor(Component):
    """Permanent-magnet DC machine with its armature inertia (thesis §3.1.2).

    The stator is fixed to the housing (the reaction torque goes to ground); the shaft is
    ``flange``. With armature current ``i`` [A], speed ``w`` [rad/s] and motor constant
    ``k`` [N·m/A = V·s/rad]:

    ``tau_em = k · i``                      electromagnetic torque [N·m]

    ``J · ẇ = tau_em - d · w + flange.tau``   (``flange.tau``: load torque on the shaft)

    Two drives, chosen with ``drive``:

    ``"voltage"`` (default)
        input armature voltage ``v`` [V]; state ``i_a`` [A] with
        ``L · di_a/dt = v - R · i_a - k · w``. Energy: kinetic ``½ J w²``, magnetic
        ``½ L i_a²`` (declared as potential: it is not a motion state), dissipated
        ``R i_a² + d w²``, supplied ``v · i_a``.
    ``"current"``
        input current command ``i_cmd`` [A] of an ideal current-controlled drive,
        ``i = i_cmd``, no electrical state (``L`` is then unused). Supplied power is the
        drive's electrical power ``(R · i_cmd + k · w) · i_cmd``; dissipated
        ``R i_cmd² + d w²``.

    Outputs: ``i`` [A] (armature current) and ``tau_em`` [N·m].

    Parameters
    ----------
    name
        Component name.
    drive
        ``"voltage"`` or ``"current"``.
    w_start
        Start speed [rad/s].
    i_start
        Start armature current [A] (voltage drive only).
    """

    J = Parameter("kg*m^2", default=0.05, positive=True, doc="armature (rotor) inertia")
    R = Parameter("Ohm", default=0.5, lower=0.0, doc="armature resistance")
    L = Parameter("H", default=5e-3, positive=True, doc="armature inductance")
    k = Parameter("N*m/A", default=0.5, positive=True, doc="motor constant (= back-EMF V*s/rad)")
    d = Parameter("N*m*s/rad", default=0.0, lower=0.0, doc="viscous loss coefficient")

    DRIVES = ("voltage", "current")

    def __init__(
        self, name: str, *, drive: str = "voltage", w_start: float = 0.0, i_start: float = 0.0
    ) -> None:
        super().__init__(name)
        if drive not in self.DRIVES:
            raise AssemblyError(f"{name}: unknown drive {drive!r} (one of {list(self.DRIVES)})")
        self.drive = drive
        self.flange = self.add_flange("flange")
        self.w = self.add_state("w", "rad/s", start=w_start, motion=True, doc="shaft speed")
        if drive == "voltage":
            self.v = self.add_input("v", "V")
            self.i_a = self.add_state("i_a", "A", start=i_start, doc="armature current")
        else:
            self.i_cmd = self.add_input("i_cmd", "A")
        self.i = self.add_output("i", "A")
        self.tau_em = self.add_output("tau_em", "N*m")

    def equations(self, eq: Equations) -> None:
        w = self.w.sym
        eq.rigid(self.flange.w, w)
        if self.drive == "voltage":
            i = self.i_a.sym
            eq.add(self.L * eq.der(i) - (self.v.sym - self.R * i - self.k * w))
            supplied = self.v.sym * i
            eq.energy(potential=0.5 * self.L * i**2)
        else:
            i = self.i_cmd.sym
            supplied = (self.R * i + self.k * w) * i
        tau_em = self.k * i
        eq.add(self.J * eq.der(w) - (tau_em - self.d * w + self.flange.tau))
        eq.output(self.i, i)
        eq.output(self.tau_em, tau_em)
        eq.energy(
            kinetic=0.5 * self.J * w**2,
            dissipated=self.R * i**2 + self.d * w**2,
            supplied=supplied,
        )
