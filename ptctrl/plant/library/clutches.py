"""Clutches with true stick-slip: a multi-plate friction clutch and a one-way clutch.

Both are massless and switch between a rigid (stuck/locked) mode, in which the
assembler merges the two shafts into one speed state, and a free or slipping mode, in
which each side keeps its own state. Mode changes are guarded events: each mode declares
``expr >= 0`` conditions (:meth:`~ptctrl.plant.component.Equations.guard`) that hold
while it lasts.

Sign convention: ``flange.tau`` is the torque acting on the component through that
flange (see :mod:`ptctrl.plant.connectors`); the torque a component exerts on the shaft
connected at a flange is ``-flange.tau``.
"""

from __future__ import annotations

import casadi as ca

from ptctrl.errors import ModeError
from ptctrl.plant.component import Component, Equations, Mode, Parameter

__all__ = ["FrictionClutch", "OneWayClutch"]


def _check_initial(component: str, values: tuple[str, ...], initial: str) -> str:
    if initial not in values:
        raise ModeError(f"{component}: unknown initial mode {initial!r} (one of {list(values)})")
    return initial


class FrictionClutch(Component):
    """Multi-plate friction clutch (or brake band) with Coulomb stick-slip.

    The commanded normal force ``f_normal`` [N] presses ``n_faces`` friction interfaces
    with inner and outer radius ``r_inner``, ``r_outer`` together. With the geometry
    factor (uniform wear; thesis eq. 5.5)

    ``C_geo = n_faces / 2 · (r_inner + r_outer)``  [m]

    the kinetic torque capacity is

    ``tau_cap = C_geo · mu · max(f_normal, 0)``  [N·m]

    (a negative command does not pull the plates apart harder than zero force).

    Variables: ``tau_c`` [N·m], the torque the clutch passes from ``flange_a`` to
    ``flange_b`` (``flange_a.tau = tau_c``, ``flange_b.tau = -tau_c``: the clutch brakes
    the a-side shaft and drives the b-side shaft with ``tau_c``), and the slip speed
    ``w_rel = w_a - w_b`` [rad/s].

    Mode variable ``state``:

    ``"slip_forward"`` (``w_rel > 0``)
        ``tau_c = +tau_cap``; guard ``w_rel >= 0``, crossing zero -> ``"stuck"``.
    ``"slip_backward"`` (``w_rel < 0``)
        ``tau_c = -tau_cap``; guard ``-w_rel >= 0``, crossing zero -> ``"stuck"``.
    ``"stuck"``
        rigid link ``w_a = w_b`` (one speed state for both sides); ``tau_c`` follows from
        the rest of the plant. Guards ``mu_static_ratio·tau_cap - tau_c >= 0`` ->
        ``"slip_forward"`` and ``mu_static_ratio·tau_cap + tau_c >= 0`` ->
        ``"slip_backward"``: the clutch breaks loose when the torque it must hold exceeds
        the static capacity.

    On locking, the simulator projects the states onto the new mode conserving the
    generalized momentum (a plastic impact, see
    :meth:`~ptctrl.plant.plant.Plant.project_state`). Dissipated power:
    ``tau_c · w_rel`` [W] (``>= 0`` while slipping, zero while stuck).

    Parameters
    ----------
    name
        Component name.
    initial
        Initial value of the mode variable ``state`` (default ``"slip_forward"``).
    """

    mu = Parameter("1", default=0.3, lower=0.0, doc="kinetic friction coefficient")
    mu_static_ratio = Parameter(
        "1", default=1.0, lower=1.0, doc="static / kinetic friction coefficient (>= 1)"
    )
    r_inner = Parameter("m", default=0.1, lower=0.0, doc="inner radius of the friction faces")
    r_outer = Parameter(
        "m", default=0.15, positive=True, doc="outer radius of the friction faces (>= r_inner)"
    )
    n_faces = Parameter("1", default=2.0, positive=True, doc="number of friction interfaces")

    MODE_VALUES = ("stuck", "slip_forward", "slip_backward")

    def __init__(self, name: str, *, initial: str = "slip_forward") -> None:
        super().__init__(name)
        self.add_mode(
            Mode("state", self.MODE_VALUES, _check_initial(name, self.MODE_VALUES, initial))
        )
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.f_normal = self.add_input("f_normal", "N")
        self.tau_c = self.add_algebraic(
            "tau_c", "N*m", doc="torque passed from flange_a to flange_b"
        )
        self.w_rel = self.add_algebraic("w_rel", "rad/s", doc="slip speed w_a - w_b")

    @property
    def geometry_factor(self) -> ca.SX:
        """``C_geo = n_faces / 2 · (r_inner + r_outer)`` [m] (thesis eq. 5.5)."""
        return 0.5 * self.n_faces * (self.r_inner + self.r_outer)

    def capacity(self) -> ca.SX:
        """Kinetic torque capacity ``C_geo · mu · max(f_normal, 0)`` [N·m]."""
        return self.geometry_factor * self.mu * ca.fmax(self.f_normal.sym, 0.0)

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        tau_c, w_rel = self.tau_c.sym, self.w_rel.sym
        cap = self.capacity()
        eq.add(w_rel - (a.w - b.w))
        eq.add(a.tau - tau_c, b.tau + tau_c)
        state = eq.modes["state"]
        if state == "stuck":
            eq.rigid(a.w, b.w)
            eq.guard(self.mu_static_ratio * cap - tau_c, "state", "slip_forward")
            eq.guard(self.mu_static_ratio * cap + tau_c, "state", "slip_backward")
        elif state == "slip_forward":
            eq.add(tau_c - cap)
            eq.guard(a.w - b.w, "state", "stuck")
        else:
            eq.add(tau_c + cap)
            eq.guard(b.w - a.w, "state", "stuck")
        eq.energy(dissipated=tau_c * (a.w - b.w))


class OneWayClutch(Component):
    """One-way (freewheel, sprag) clutch, e.g. the stator clutch of a torque converter.

    ``flange_a`` is the inner race (the stator), ``flange_b`` the outer race (the
    housing); ``w_rel = w_a - w_b`` [rad/s]. The inner race may overrun forwards
    (``w_rel > 0``) freely; it is locked to the outer race when it would turn backwards.

    Variable ``tau_hold`` [N·m]: the torque the clutch applies to the inner race
    (``tau_hold = -flange_a.tau``, ``flange_b.tau = -flange_a.tau``). It is ``>= 0`` while
    the clutch holds the inner race against a reverse (negative) torque from the rest of
    the plant, and zero when free.

    Mode variable ``state``:

    ``"free"``
        no torque on either flange; guard ``w_rel >= 0``, crossing zero -> ``"locked"``.
    ``"locked"``
        rigid link ``w_a = w_b``, torques balance; guard
        ``tau_hold + tau_threshold >= 0``, crossing zero -> ``"free"``.

    ``tau_threshold`` [N·m] (``>= 0``) is a release hysteresis: a locked clutch frees
    only once the rest of the plant drives the inner race *forwards* with more than
    ``tau_threshold``, i.e. when it would have to pull the inner race back with more than
    ``tau_threshold`` (``tau_hold < -tau_threshold``). With ``0`` (default) the clutch
    frees exactly when the holding torque reverses; a small positive value (the thesis
    uses 0.1 N·m for its stator) keeps the mode from chattering while the torque on a
    locked stator hovers around zero. While locked, the clutch can thus transmit a
    (non-physical) forward torque of at most ``tau_threshold``.

    Dissipated power: ``flange_a.tau · w_a + flange_b.tau · w_b`` [W], zero in both
    modes (an ideal clutch).

    Parameters
    ----------
    name
        Component name.
    initial
        Initial value of the mode variable ``state`` (default ``"locked"``).
    """

    tau_threshold = Parameter(
        "N*m",
        default=0.0,
        lower=0.0,
        doc="forward torque on the locked inner race above which the clutch frees",
    )

    MODE_VALUES = ("locked", "free")

    def __init__(self, name: str, *, initial: str = "locked") -> None:
        super().__init__(name)
        self.add_mode(
            Mode("state", self.MODE_VALUES, _check_initial(name, self.MODE_VALUES, initial))
        )
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.tau_hold = self.add_algebraic(
            "tau_hold", "N*m", doc="torque applied to the inner race (>= 0 when holding)"
        )
        self.w_rel = self.add_algebraic("w_rel", "rad/s", doc="overrun speed w_a - w_b")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        tau_hold, w_rel = self.tau_hold.sym, self.w_rel.sym
        eq.add(w_rel - (a.w - b.w))
        eq.add(tau_hold + a.tau, a.tau + b.tau)
        if eq.modes["state"] == "locked":
            eq.rigid(a.w, b.w)
            eq.guard(tau_hold + self.tau_threshold, "state", "free")
        else:
            eq.add(a.tau)
            eq.guard(a.w - b.w, "state", "locked")
        eq.energy(dissipated=a.tau * a.w + b.tau * b.w)
