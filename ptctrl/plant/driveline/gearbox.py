"""Four-speed automatic gearbox with clutch-to-clutch shifts (thesis eqs. 3.13–3.14, 5.2–5.3)."""

from __future__ import annotations

import casadi as ca

from ptctrl.plant.component import Component, Equations, Mode, Parameter
from ptctrl.plant.library.mechanical import gear_pair

__all__ = ["AutomaticGearbox"]

GEARS = ("N", "1", "2", "3", "4")


class AutomaticGearbox(Component):
    """Gearbox ``flange_a`` (input, turbine side) → ``flange_b`` (output, final drive).

    Mode variables:

    ``gear`` (commanded): ``"N"`` (neutral: no torque) or ``"1"`` … ``"4"``, ratios
    ``ratio_i = w_a / w_b`` and efficiencies ``efficiency_i`` of Table 3.3.

    ``phase``: ``"engaged"`` (the gear's clutch is locked: ``w_a = ratio · w_b``; power
    flowing in → out leaves ``τ_b = −η·ratio·τ_a`` — thesis 3.13 — and power flowing back
    ``τ_a = −η·τ_b/ratio``, so the efficiency always acts in the direction of power flow),
    or, during a shift, ``"slip_up"`` / ``"slip_down"``: the offgoing clutch has released
    and the oncoming clutch of ``gear`` slips with torque ``shift_capacity`` until its
    slip ``w_a/ratio − w_b`` crosses zero, when it locks (guard → ``"engaged"``). An upshift
    slips ``"slip_up"`` (the input is above its new synchronous speed and is pulled down),
    a downshift ``"slip_down"`` (the input is pulled up). The shift is therefore an
    inertia phase through a friction clutch — speeds change continuously, no jump — with
    the torque converter decoupling the engine from the turbine-side speed change. The
    torque phase (the overlap of the two clutches) is collapsed into the instant of the
    command: the output torque steps to the oncoming clutch's capacity. Command a shift
    with both variables, e.g. ``{"gearbox.gear": "2", "gearbox.phase": "slip_up"}``.

    ``power_flow`` (guarded): ``"forward"`` while the input delivers power, ``"reverse"``
    while the output drives the input (engine braking); only used while engaged. Judged by
    the input torque in the direction of rotation, with a hysteresis ``torque_band`` and
    kept unchanged below ``w_band`` (at a standstill the power is zero either way).
    """

    ratio_1 = Parameter("1", default=2.8, positive=True, doc="gear 1 ratio (Table 3.3)")
    ratio_2 = Parameter("1", default=1.6, positive=True, doc="gear 2 ratio")
    ratio_3 = Parameter("1", default=1.1, positive=True, doc="gear 3 ratio")
    ratio_4 = Parameter("1", default=0.8, positive=True, doc="gear 4 ratio")
    efficiency_1 = Parameter("1", default=0.94, positive=True, upper=1.0, doc="gear 1 efficiency")
    efficiency_2 = Parameter("1", default=0.94, positive=True, upper=1.0, doc="gear 2 efficiency")
    efficiency_3 = Parameter("1", default=1.0, positive=True, upper=1.0, doc="gear 3 efficiency")
    efficiency_4 = Parameter("1", default=0.98, positive=True, upper=1.0, doc="gear 4 efficiency")
    torque_band = Parameter(
        "N*m",
        default=0.5,
        positive=True,
        doc="power-flow hysteresis: the input torque must reverse by more to switch",
    )
    w_band = Parameter(
        "rad/s", default=1.0, positive=True, doc="speed below which the direction is kept"
    )
    # Output-side torque of the oncoming clutch. An upshift completes only if it exceeds
    # ratio × turbine torque: at WOT in 2nd up to 1.6 × (stall ratio 2 × ~200 N·m) ≈ 650
    # N·m, so 250 N·m left a WOT launch slipping from the 1-2 shift to 4th gear; 800 N·m
    # completes every WOT shift of both engines and leaves part-load cycle KPIs unchanged.
    shift_capacity = Parameter(
        "N*m",
        default=800.0,
        positive=True,
        doc="torque of the slipping oncoming clutch during a shift (output side)",
    )

    modes_declared = (
        Mode("gear", GEARS, "1", commanded=True),
        Mode("phase", ("engaged", "slip_up", "slip_down"), "engaged"),
        Mode("power_flow", ("forward", "reverse"), "forward"),
    )

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.ratio = self.add_algebraic("ratio", "1", doc="ratio of the selected gear (0 in N)")

    def gear_ratio(self, gear: str) -> ca.SX:
        """Ratio parameter of ``gear`` (``"1"`` … ``"4"``)."""
        return getattr(self, f"ratio_{gear}")

    def gear_efficiency(self, gear: str) -> ca.SX:
        """Efficiency parameter of ``gear``."""
        return getattr(self, f"efficiency_{gear}")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        gear, phase = eq.modes["gear"], eq.modes["phase"]
        if gear == "N":
            eq.add(a.tau, b.tau, self.ratio.sym)
            eq.energy(dissipated=ca.SX(0.0))
            return
        n, eff = self.gear_ratio(gear), self.gear_efficiency(gear)
        eq.add(self.ratio.sym - n)
        if phase == "engaged":
            # the engaged gear is an ideal gear pair whose efficiency acts both ways
            gear_pair(eq, a, b, n, eff, eff, self.torque_band, self.w_band)
        else:
            cap = self.shift_capacity
            slip = a.w / n - b.w
            if phase == "slip_up":
                eq.add(a.tau - cap / n, b.tau + eff * cap)
                eq.guard(slip, "phase", "engaged")
            else:
                eq.add(b.tau - cap, a.tau + eff * cap / n)
                eq.guard(-slip, "phase", "engaged")
        eq.energy(dissipated=a.tau * a.w + b.tau * b.w)
