"""The dynamometer of the test benches: a PMDC machine on a current drive under a speed PID.

One record, :class:`Dynamometer`, holds the numbers of a bench's dynamometer and serves
its three uses:

* the machine of an acausal bench, :class:`~ptctrl.plant.library.PMDCMotor` with an ideal
  current drive (:meth:`Dynamometer.machine`, :meth:`Dynamometer.machine_parameters`): the
  converter bench's pump and turbine dynamometers (thesis §3.1.2) and the engine bench's;
* the speed loop of the engine bench (thesis §4.1.7): a
  :class:`~ptctrl.plant.library.PID` on the speed driving the machine's current
  (:meth:`Dynamometer.add_speed_controlled`, :meth:`Dynamometer.controller_parameters`);
* the load of the fast four-cylinder path,
  :meth:`~ptctrl.plant.engine.cylinder.cycle_sim.CycleResolvedEngine.simulate`, which
  integrates the same equations in its compiled crank window.

Equations (4.46–4.48): with ``e = w_ref − w`` [rad/s] and ``ė_f`` the error's derivative
through a first-order filter ``T_f``, the current ``i = K_P(e + ∫e/t_I + t_D ė_f)``; the
machine's shaft torque ``k·i − d·w`` on an armature of inertia ``J`` rigidly on the shaft.
The record keeps the thesis's gains ``K_P, t_I, t_D``; the PID component's parallel gains
are ``ki = K_P/t_I`` and ``kd = K_P·t_D``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ptctrl.plant.builder import PlantBuilder
from ptctrl.plant.connectors import Flange
from ptctrl.plant.library.electrical import PMDCMotor
from ptctrl.plant.library.sensors import SpeedSensor
from ptctrl.plant.library.signals import PID
from ptctrl.units import rpm_to_rad_s

__all__ = ["Dynamometer"]


@dataclass(frozen=True)
class Dynamometer:
    """PMDC dynamometer with an ideal current drive and a PID on speed (module docstring).

    The defaults are the engine bench's (thesis §4.1.7): a 1 N·m/A machine with a stiff
    current drive holding 3000 rpm with ``K_P = 50 A/(rad/s)``, ``t_I = 1 s``,
    ``t_D = 5 s`` and a 50 ms derivative filter.

    Attributes
    ----------
    w_ref
        Speed reference [rad/s].
    kp
        Proportional gain ``K_P`` [A/(rad/s)].
    ti
        Integral time ``t_I`` [s].
    td
        Derivative time ``t_D`` [s].
    filter_time
        Time constant ``T_f`` of the derivative filter [s].
    k
        Motor constant [N·m/A].
    J
        Armature inertia [kg·m²].
    d
        Viscous loss coefficient [N·m·s/rad].
    R
        Armature resistance [Ω] (sets the drive's electrical power only).
    """

    w_ref: float = rpm_to_rad_s(3000)
    kp: float = 50.0
    ti: float = 1.0
    td: float = 5.0
    filter_time: float = 0.05
    k: float = 1.0
    J: float = 0.05
    d: float = 0.005
    R: float = 0.05

    def machine(self, name: str, *, w_start: float = 0.0) -> PMDCMotor:
        """The machine as a plant component: a :class:`PMDCMotor` on a current drive."""
        return PMDCMotor(name, drive="current", w_start=w_start)

    def machine_parameters(self, name: str) -> dict[str, float]:
        """Parameter values of the machine component ``name``, by path."""
        return {f"{name}.J": self.J, f"{name}.k": self.k, f"{name}.R": self.R, f"{name}.d": self.d}

    def controller_parameters(self, name: str) -> dict[str, float]:
        """Parameter values of the speed PID ``name`` (parallel gains), by path."""
        return {
            f"{name}.kp": self.kp,
            f"{name}.ki": self.kp / self.ti,
            f"{name}.kd": self.kp * self.td,
            f"{name}.T_d": self.filter_time,
        }

    @classmethod
    def from_parameters(
        cls, values: Mapping[str, float], *, machine: str, controller: str, w_ref: float
    ) -> Dynamometer:
        """The record of a bench's parameter values (machine ``machine``, PID ``controller``).

        The inverse of :meth:`machine_parameters` and :meth:`controller_parameters`:
        ``t_I = kp/ki``, ``t_D = kd/kp``.
        """
        kp = values[f"{controller}.kp"]
        return cls(
            w_ref=w_ref,
            kp=kp,
            ti=kp / values[f"{controller}.ki"],
            td=values[f"{controller}.kd"] / kp,
            filter_time=values[f"{controller}.T_d"],
            k=values[f"{machine}.k"],
            J=values[f"{machine}.J"],
            d=values[f"{machine}.d"],
            R=values[f"{machine}.R"],
        )

    def add_speed_controlled(
        self,
        b: PlantBuilder,
        shaft: Flange,
        speed_at: Flange,
        *,
        machine: str = "dyno",
        sensor: str = "speed",
        controller: str = "speed_pid",
        w_start: float = 0.0,
    ) -> tuple[PMDCMotor, PID]:
        """Add the machine on ``shaft``, a speed sensor at ``speed_at`` and the speed PID.

        The PID's input ``<controller>.reference`` is the speed reference [rad/s]; its
        output drives the machine's current. Give the plant :meth:`machine_parameters` and
        :meth:`controller_parameters` of the same names.

        Returns
        -------
        (machine, controller)
            The added machine and PID components.
        """
        dyno = b.add(self.machine(machine, w_start=w_start))
        speed = b.add(SpeedSensor(sensor))
        pid = b.add(PID(controller, input_unit="rad/s", output_unit="A"))
        b.connect(shaft, dyno.flange)
        b.connect(speed_at, speed.flange)
        b.connect(speed.w, pid.measurement)
        b.connect(pid.y, dyno.i_cmd)
        return dyno, pid
