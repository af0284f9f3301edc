"""Signal-domain blocks: controllers and switches acting on real signals (no flanges)."""

from __future__ import annotations

from ptctrl.errors import AssemblyError
from ptctrl.plant.component import Component, Equations, Mode, Parameter

__all__ = ["PID", "Switch"]


class PID(Component):
    """PID controller on the error ``e = reference - measurement`` with a filtered D part.

    ``y = kp · e + ki · ∫e dt + kd · ė_f``

    The derivative is taken through a first-order filter ``s / (T_d s + 1)``: the state
    ``e_filt`` follows ``T_d · ė_filt = e - e_filt`` and ``ė_f = (e - e_filt) / T_d``. The
    state ``integral`` obeys ``integral' = e``. Both are ordinary states of the plant;
    start ``e_filt`` at the initial error to avoid a derivative kick at ``t = 0``.

    The controller is linear and smooth (differentiable everywhere, as linearization and
    MPC need it). It has **no output limits and no anti-windup**: a hard clamp would make
    the plant non-differentiable, and a smooth saturation would bend the output inside the
    limits. Limit the actuator downstream if you need to, knowing that the integral then
    winds up.

    **Switchable controllers.** With ``switchable=True`` the controller has the commanded
    mode variable ``state`` ∈ (``"active"``, ``"frozen"``) (path ``"<name>.state"``, set
    with ``mode_schedule`` or :meth:`~ptctrl.sim.simulator.Simulator.command_modes`):

    ``"active"``
        the equations above.
    ``"frozen"``
        the integrator holds its value (``integral' = 0``); the derivative filter keeps
        tracking the error and the output is still computed from the same formula, so
        the controller can be observed while it does not act.

    This is for handing an actuator between controllers with a
    :class:`Switch`: the controller that is not selected is frozen, so its integral does
    not wind up on an error it cannot influence, and it resumes from its held integral
    when it is activated. For a bumpless hand-over, give the waiting controller an
    ``integral_start`` with ``ki · integral_start`` equal to the actuator command at the
    switching instant, and a reference equal to the measurement there (then ``e ≈ 0``
    and the output does not jump). Mode changes keep the controller states: they carry
    no kinetic energy, so the simulator's projection leaves them unchanged.

    Units are those of the signals: with ``e`` in ``[e]`` and ``y`` in ``[y]``, ``kp`` is
    in ``[y]/[e]``, ``ki`` in ``[y]/([e]·s)`` and ``kd`` in ``[y]·s/[e]``; the declared
    units assume dimensionless signals. A signal block stores and dissipates no physical
    energy, so it declares none.

    Parameters
    ----------
    name
        Component name.
    input_unit, output_unit
        Units of the ``reference``/``measurement`` inputs and of the output ``y``.
    integral_start
        Start value of the ``integral`` state [input unit · s].
    e_filt_start
        Start value of the derivative filter state ``e_filt`` [input unit].
    switchable
        Declare the commanded mode ``state`` (``"active"``/``"frozen"``).
    initial_mode
        Initial value of ``state`` when ``switchable`` (``"active"`` or ``"frozen"``).
    """

    kp = Parameter("1", default=1.0, doc="proportional gain")
    ki = Parameter("1/s", default=0.0, doc="integral gain")
    kd = Parameter("s", default=0.0, doc="derivative gain")
    T_d = Parameter("s", default=1e-3, positive=True, doc="derivative filter time constant")

    STATES = ("active", "frozen")

    def __init__(
        self,
        name: str,
        *,
        input_unit: str = "1",
        output_unit: str = "1",
        integral_start: float = 0.0,
        e_filt_start: float = 0.0,
        switchable: bool = False,
        initial_mode: str = "active",
    ) -> None:
        super().__init__(name)
        if initial_mode not in self.STATES:
            raise AssemblyError(
                f"{name}: initial_mode={initial_mode!r}, expected one of {list(self.STATES)}"
            )
        if not switchable and initial_mode != "active":
            raise AssemblyError(f"{name}: initial_mode={initial_mode!r} needs switchable=True")
        self.switchable = switchable
        self.reference = self.add_input("reference", input_unit)
        self.measurement = self.add_input("measurement", input_unit)
        self.y = self.add_output("y", output_unit)
        self.e = self.add_algebraic("e", input_unit, doc="error reference - measurement")
        self.integral = self.add_state(
            "integral", f"({input_unit})*s", start=integral_start, doc="integral of the error"
        )
        self.e_filt = self.add_state(
            "e_filt", input_unit, start=e_filt_start, doc="error through the D filter lag"
        )
        if switchable:
            self.add_mode(Mode("state", self.STATES, initial_mode, commanded=True))

    def equations(self, eq: Equations) -> None:
        e = self.e.sym
        d_filtered = (e - self.e_filt.sym) / self.T_d
        frozen = self.switchable and eq.modes["state"] == "frozen"
        eq.add(e - (self.reference.sym - self.measurement.sym))
        eq.add(eq.der(self.integral.sym) - (0.0 if frozen else e))
        eq.add(eq.der(self.e_filt.sym) - d_filtered)
        eq.output(self.y, self.kp * e + self.ki * self.integral.sym + self.kd * d_filtered)


class Switch(Component):
    """Selects one of two real signals: ``y = in_a`` or ``y = in_b``.

    The commanded mode variable ``select`` ∈ (``"a"``, ``"b"``) (path
    ``"<name>.select"``) chooses the input passed to the output ``y``; change it with
    ``mode_schedule`` or :meth:`~ptctrl.sim.simulator.Simulator.command_modes`. The
    unselected input is read by nobody, so whatever feeds it (a frozen :class:`PID`)
    keeps running without acting. The output jumps at a switch unless the two inputs
    agree there; see :class:`PID` for bumpless hand-over between controllers.

    Typical use: a dynamometer drive command fed by a torque controller (``a``) and a
    speed controller (``b``). A signal block stores and dissipates no energy.

    Parameters
    ----------
    name
        Component name.
    unit
        Unit of both inputs and the output.
    initial
        Initial value of ``select`` (``"a"`` or ``"b"``).
    """

    SELECT = ("a", "b")

    def __init__(self, name: str, *, unit: str = "1", initial: str = "a") -> None:
        super().__init__(name)
        if initial not in self.SELECT:
            raise AssemblyError(f"{name}: initial={initial!r}, expected one of {self.SELECT}")
        self.in_a = self.add_input("in_a", unit)
        self.in_b = self.add_input("in_b", unit)
        self.y = self.add_output("y", unit)
        self.add_mode(Mode("select", self.SELECT, initial, commanded=True))

    def equations(self, eq: Equations) -> None:
        chosen = self.in_a if eq.modes["select"] == "a" else self.in_b
        eq.output(self.y, chosen.sym)
