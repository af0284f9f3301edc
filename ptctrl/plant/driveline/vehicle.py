"""Longitudinal vehicle dynamics (thesis eqs. 5.10–5.13) and the road load they define."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import ModuleType
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.errors import ParameterError
from ptctrl.plant.component import Component, Equations, Parameter

__all__ = ["AERO_SMOOTHING", "RoadLoad", "Vehicle"]

#: ``ε`` [m²/s²] of the smoothed ``|v| ≈ √(v² + ε)`` in the plant's aerodynamic drag (its
#: derivative stays continuous through a still-standing car).
AERO_SMOOTHING = 1e-6


def _math(*values: Any) -> ModuleType:
    """CasADi if any value is a CasADi expression, else numpy: one road load for both."""
    return ca if any(isinstance(x, ca.SX | ca.MX | ca.DM) for x in values) else np


@dataclass(frozen=True)
class RoadLoad:
    """The road load of a :class:`Vehicle`: rolling resistance, aerodynamic drag, grade force.

    The one definition of these forces: the plant's :class:`Vehicle` writes its equations
    with it (its fields then hold the component's CasADi parameter symbols), and the
    drivers' feed-forward, the gear-sequence DP and the quasi-static model take it with
    numbers from a parameter mapping (:meth:`from_parameters`). The methods accept floats,
    numpy arrays or CasADi expressions.

    Attributes
    ----------
    m, g, c_r, v_r, c_d, A_front, rho_air
        The :class:`Vehicle` parameters of the same names (SI units).
    """

    m: Any
    g: Any
    c_r: Any
    v_r: Any
    c_d: Any
    A_front: Any
    rho_air: Any

    @classmethod
    def from_parameters(cls, params: Mapping[str, float], name: str = "vehicle") -> RoadLoad:
        """The road load of the vehicle component ``name`` with values from ``params``.

        Parameters missing from ``params`` take the :class:`Vehicle` declaration's default.

        Raises
        ------
        ParameterError
            A parameter has neither a value nor a declared default.
        """
        declared = Vehicle.parameter_declarations()
        values: dict[str, float] = {}
        for f in fields(cls):
            path = f"{name}.{f.name}"
            value = params.get(path, declared[f.name].default)
            if value is None:
                raise ParameterError(f"{path}: no value given and no declared default")
            values[f.name] = float(value)
        return cls(**values)

    @property
    def f0(self) -> Any:
        """``c_r m g`` [N]: rolling resistance on the flat at speed (feed-forward ``f0``)."""
        return self.c_r * self.m * self.g

    @property
    def f2(self) -> Any:
        """``½ c_d ρ A`` [N·s²/m²]: the drag coefficient of ``F_aero`` (feed-forward ``f2``)."""
        return 0.5 * self.c_d * self.rho_air * self.A_front

    def rolling(self, v: Any, grade: Any = 0.0) -> Any:
        """Rolling resistance ``c_r m g cos α · tanh(v/v_r)`` [N] (5.11, its sign smoothed
        through standstill so that it never pushes) at speed ``v`` [m/s], grade [rad]."""
        xp = _math(self.f0, v, grade)
        return self.f0 * xp.cos(grade) * xp.tanh(v / self.v_r)

    def aerodynamic(self, v_air: Any, smoothing: float = AERO_SMOOTHING) -> Any:
        """Aerodynamic drag ``½ c_d ρ A |v_air| v_air`` [N] (5.12) at air speed ``v_air``
        [m/s], ``|v_air|`` as ``√(v_air² + smoothing)`` (0: the exact ``|v_air|``)."""
        xp = _math(self.f2, v_air)
        return self.f2 * xp.sqrt(v_air**2 + smoothing) * v_air

    def gravity(self, grade: Any) -> Any:
        """Grade force ``m g sin α`` [N] (5.10) on a grade ``α`` [rad]."""
        xp = _math(self.m, grade)
        return self.m * self.g * xp.sin(grade)


class Vehicle(Component):
    """Chassis mass on a road of grade ``grade`` [rad] in a wind ``wind`` [m/s] (inputs).

    ``m v̇ = F_x − F_roll − F_aero − F_grav`` (5.13) with the :class:`RoadLoad` forces
    ``F_grav = m g sin α`` (5.10), ``F_roll = c_r m g cos α · tanh(v/v_r)`` (5.11, its sign
    smoothed through standstill so rolling resistance never pushes),
    ``F_aero = ½ c_d ρ A |v − v_w|(v − v_w)`` (5.12; ``wind`` is the air speed along the
    direction of travel, a head wind is negative).
    ``F_x`` is what the tires push through ``flange`` (connect one or more tires). States:
    speed ``v`` [m/s], distance ``s`` [m] and height gained ``h`` [m] (``ḣ = v sin α``), so
    the work against gravity is stored as potential energy ``m g h``.
    """

    m = Parameter("kg", default=1417.0, positive=True, doc="vehicle mass (Tables 3.4, 5.1)")
    c_d = Parameter("1", default=0.35, lower=0.0, doc="drag coefficient")
    A_front = Parameter("m^2", default=2.58, positive=True, doc="frontal area")
    rho_air = Parameter("kg/m^3", default=1.2, positive=True, doc="air density")
    c_r = Parameter("1", default=0.012, lower=0.0, doc="rolling resistance coefficient")
    g = Parameter("m/s^2", default=9.81, positive=True, doc="gravitational acceleration")
    v_r = Parameter("m/s", default=0.05, positive=True, doc="rolling-resistance sign smoothing")

    def __init__(self, name: str, *, v_start: float = 0.0) -> None:
        super().__init__(name)
        self.flange = self.add_tflange("flange")
        self.grade = self.add_input("grade", "rad")
        self.wind = self.add_input("wind", "m/s")
        self.v = self.add_state("v", "m/s", start=v_start, motion=True, doc="speed")
        self.s = self.add_state("s", "m", doc="distance travelled")
        self.h = self.add_state("h", "m", doc="height gained")
        self.F_roll = self.add_algebraic("F_roll", "N", doc="rolling resistance")
        self.F_aero = self.add_algebraic("F_aero", "N", doc="aerodynamic drag")
        self.F_grav = self.add_algebraic("F_grav", "N", doc="grade force")
        self.acceleration = self.add_algebraic("a", "m/s^2", doc="acceleration")

    def road_load(self) -> RoadLoad:
        """The :class:`RoadLoad` in this component's parameter symbols (inside equations)."""
        return RoadLoad(
            m=self.m,
            g=self.g,
            c_r=self.c_r,
            v_r=self.v_r,
            c_d=self.c_d,
            A_front=self.A_front,
            rho_air=self.rho_air,
        )

    def equations(self, eq: Equations) -> None:
        v, alpha = self.v.sym, self.grade.sym
        road = self.road_load()
        eq.rigid(self.flange.v, v)
        eq.add(
            self.F_roll.sym - road.rolling(v, alpha),
            self.F_aero.sym - road.aerodynamic(v - self.wind.sym),
            self.F_grav.sym - road.gravity(alpha),
        )
        net = self.flange.f - self.F_roll.sym - self.F_aero.sym - self.F_grav.sym
        eq.add(self.m * eq.der(v) - net, self.acceleration.sym - eq.der(v))
        eq.add(eq.der(self.s.sym) - v, eq.der(self.h.sym) - v * ca.sin(alpha))
        eq.energy(
            kinetic=0.5 * self.m * v**2,
            potential=self.m * self.g * self.h.sym,
            dissipated=(self.F_roll.sym + self.F_aero.sym) * v,
        )
