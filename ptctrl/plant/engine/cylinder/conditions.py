"""Inputs of the cylinder models: geometry, burn laws and the operating point of a cycle.

Units are SI except where a field name says otherwise (``rpm``, ``*_deg``). Every
dataclass validates what it can; :meth:`CycleConditions.validate` raises
:class:`~ptctrl.errors.ParameterError` with a message that names the input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.cylinder import geometry, thermo

__all__ = ["BlizardKeckLaw", "CycleConditions", "CylinderGeometry", "WiebeLaw"]


@dataclass(frozen=True)
class CylinderGeometry:
    """Cylinder geometry (Table 4.1): bore, stroke, rod [m], compression ratio [1]."""

    bore: float = 0.085
    stroke: float = 0.1
    rod: float = 0.17
    compression_ratio: float = 10.0

    def __post_init__(self) -> None:
        for name in ("bore", "stroke", "rod"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"cylinder {name} must be > 0 [m], got {getattr(self, name)}")
        if not self.rod > self.stroke / 2:
            raise ParameterError(f"rod ({self.rod} m) must be longer than the crank radius")
        if not (math.isfinite(self.compression_ratio) and self.compression_ratio > 1):
            raise ParameterError(f"compression ratio must be > 1, got {self.compression_ratio}")

    @property
    def displaced_volume(self) -> float:
        """Swept volume of the cylinder [m³]."""
        return float(geometry.displaced_volume(self.bore, self.stroke))


@dataclass(frozen=True)
class WiebeLaw:
    """Wiebe burn law (4.9 corrected): efficiency ``a``, form ``m``, duration, delay [deg]."""

    a: float = 5.0
    m: float = 2.0
    duration_deg: float = 60.0
    delay_deg: float = 0.0


@dataclass(frozen=True)
class BlizardKeckLaw:
    """Blizard–Keck entrainment: intake valve diameter and maximum lift, kernel radius [m]."""

    valve_diameter: float = 0.034
    valve_lift: float = 0.0085
    kernel_radius: float = 1.5e-3


@dataclass(frozen=True)
class CycleConditions:
    """Operating point of one closed cycle.

    Attributes
    ----------
    rpm
        Engine speed [rpm] (constant over the cycle).
    trapped_mass
        Charge mass at IVC [kg] (fresh mixture plus diluent).
    spark_advance_deg
        Spark advance before firing TDC [deg] (negative: after TDC).
    phi
        Equivalence ratio Φ [1], 0.5 … 1.6.
    T_ivc, T_wall
        Charge temperature at IVC and wall temperature [K].
    x_dil
        Diluent (EGR, residual) mass fraction of the charge [1].
    p_exhaust
        Exhaust pressure for the blowdown temperature (4.21, 4.22) [Pa].
    p_crankcase
        Pressure under the piston (4.45) [Pa].
    hohenberg_c, hohenberg_speed_offset
        Hohenberg constant (130) and mean-piston-speed offset (1.4 m/s).
    lhv
        Lower heating value [J/kg].
    burn
        :class:`WiebeLaw` or :class:`BlizardKeckLaw`.
    """

    rpm: float = 3000.0
    trapped_mass: float = 0.5e-3
    spark_advance_deg: float = 30.0
    phi: float = 1.0
    T_ivc: float = 330.0
    T_wall: float = 473.0
    x_dil: float = 0.0
    p_exhaust: float = 1.1e5
    p_crankcase: float = 1.0e5
    hohenberg_c: float = 130.0
    hohenberg_speed_offset: float = 1.4
    lhv: float = thermo.LHV_ISOOCTANE
    burn: WiebeLaw | BlizardKeckLaw = field(default_factory=WiebeLaw)

    def validate(self) -> None:
        """Raise :class:`~ptctrl.errors.ParameterError` for inputs outside the model."""
        if not (math.isfinite(self.rpm) and self.rpm > 0):
            raise ParameterError(f"engine speed must be > 0 rpm, got {self.rpm}")
        if not (math.isfinite(self.trapped_mass) and self.trapped_mass > 0):
            raise ParameterError(f"trapped mass must be > 0 kg, got {self.trapped_mass}")
        if not (math.isfinite(self.phi) and 0.5 <= self.phi <= 1.6):
            raise ParameterError(f"equivalence ratio phi must be in [0.5, 1.6], got {self.phi}")
        sa = self.spark_advance_deg
        if not (math.isfinite(sa) and -180.0 < sa < 180.0):
            raise ParameterError(
                f"spark advance {sa} deg BTDC is outside the closed cycle: the spark must "
                "come after IVC (180 deg BTDC) and before EVO (180 deg ATDC)"
            )
        for name in ("T_ivc", "T_wall", "p_exhaust", "lhv", "hohenberg_c"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be > 0, got {value}")
        if not (0.0 <= self.x_dil < 1.0):
            raise ParameterError(f"diluent fraction x_dil must be in [0, 1), got {self.x_dil}")
        b = self.burn
        if isinstance(b, WiebeLaw):
            if not (b.a > 0 and b.m > -1 and b.duration_deg > 0 and b.delay_deg >= 0):
                raise ParameterError(f"Wiebe law needs a > 0, m > -1, duration > 0: {b}")
            start = -sa + b.delay_deg + b.duration_deg * (1e-5 / b.a) ** (1 / (b.m + 1))
            if start >= 180.0:
                raise ParameterError(
                    f"spark advance {sa} deg BTDC: combustion would start after EVO "
                    "(spark after TDC beyond the cycle)"
                )
        elif not (b.valve_diameter > 0 and b.valve_lift > 0 and b.kernel_radius > 0):
            raise ParameterError(f"Blizard-Keck law needs positive sizes: {b}")
