"""Signal-domain blocks: controllers acting on real signals (no flanges)."""

from __future__ import annotations

from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["PID"]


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
        Start value of the ``integral`` state.
    e_filt_start
        Start value of the derivative filter state ``e_filt``.
    """

    kp = Parameter("1", default=1.0, doc="proportional gain")
    ki = Parameter("1/s", default=0.0, doc="integral gain")
    kd = Parameter("s", default=0.0, doc="derivative gain")
    T_d = Parameter("s", default=1e-3, positive=True, doc="derivative filter time constant")

    def __init__(
        self,
        name: str,
        *,
        input_unit: str = "1",
        output_unit: str = "1",
        integral_start: float = 0.0,
        e_filt_start: float = 0.0,
    ) -> None:
        super().__init__(name)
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

    def equations(self, eq: Equations) -> None:
        e = self.e.sym
        d_filtered = (e - self.e_filt.sym) / self.T_d
        eq.add(e - (self.reference.sym - self.measurement.sym))
        eq.add(eq.der(self.integral.sym) - e)
        eq.add(eq.der(self.e_filt.sym) - d_filtered)
        eq.output(self.y, self.kp * e + self.ki * self.integral.sym + self.kd * d_filtered)
