"""Units: SI inside, conversions at the edges.

Parameter files may state a value in a unit other than the declared SI unit; this
module converts the few units powertrain engineers actually write. It is a table, not
a units algebra: a unit it does not know is an error, never a guess.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

#: A quantity the conversions accept and return as given: a float, or a numpy array of
#: floats (element-wise); CasADi expressions work too (untyped for the type checker).
Quantity = TypeVar("Quantity", float, "NDArray[np.float64]")

__all__ = [
    "UNIT_FACTORS",
    "Quantity",
    "convert_to_si",
    "deg_to_rad",
    "kmh_to_m_s",
    "m_s_to_kmh",
    "pa_to_bar",
    "rad_s_to_rpm",
    "rad_to_deg",
    "rpm_to_rad_s",
]

# unit -> (SI unit it converts to, factor): value_si = factor * value
UNIT_FACTORS: dict[str, tuple[str, float]] = {
    "deg": ("rad", math.pi / 180.0),
    "rpm": ("rad/s", math.pi / 30.0),
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    "cm^2": ("m^2", 1e-4),
    "mm^2": ("m^2", 1e-6),
    "g": ("kg", 1e-3),
    "bar": ("Pa", 1e5),
    "kPa": ("Pa", 1e3),
    "km/h": ("m/s", 1.0 / 3.6),
    "L": ("m^3", 1e-3),
    "cc": ("m^3", 1e-6),
    "%": ("1", 1e-2),
    "ms": ("s", 1e-3),
    "kW": ("W", 1e3),
    "MJ/kg": ("J/kg", 1e6),
    "degC": ("K", 1.0),  # offset handled in convert_to_si
}


def convert_to_si(value: float, unit: str, si_unit: str) -> float:
    """Convert ``value`` given in ``unit`` to the declared ``si_unit``.

    Parameters
    ----------
    value
        Number as written in the file.
    unit
        Unit as written in the file (e.g. ``"deg"``).
    si_unit
        Unit the parameter is declared in (e.g. ``"rad"``).

    Returns
    -------
    float
        The value in ``si_unit``.

    Raises
    ------
    ValueError
        If ``unit`` is unknown or does not convert to ``si_unit``.
    """
    if unit == si_unit:
        return float(value)
    if unit not in UNIT_FACTORS:
        raise ValueError(f"unknown unit '{unit}' (declared unit is '{si_unit}')")
    target, factor = UNIT_FACTORS[unit]
    if target != si_unit:
        raise ValueError(f"unit '{unit}' converts to '{target}', not to the declared '{si_unit}'")
    if unit == "degC":
        return float(value) + 273.15
    return factor * float(value)


def rpm_to_rad_s(speed_rpm: Quantity) -> Quantity:
    """Convert a rotational speed from rpm to rad/s."""
    return speed_rpm * math.pi / 30.0


def rad_s_to_rpm(speed_rad_s: Quantity) -> Quantity:
    """Convert a rotational speed from rad/s to rpm."""
    return speed_rad_s * 30.0 / math.pi


def m_s_to_kmh(speed_m_s: Quantity) -> Quantity:
    """Convert a speed from m/s to km/h."""
    return speed_m_s * 3.6


def kmh_to_m_s(speed_kmh: Quantity) -> Quantity:
    """Convert a speed from km/h to m/s."""
    return speed_kmh / 3.6


def deg_to_rad(angle_deg: Quantity) -> Quantity:
    """Convert an angle from degrees to radians (as :func:`math.radians`, for arrays too)."""
    return angle_deg * (math.pi / 180.0)


def rad_to_deg(angle_rad: Quantity) -> Quantity:
    """Convert an angle from radians to degrees (as :func:`math.degrees`, for arrays too)."""
    return angle_rad * (180.0 / math.pi)


def pa_to_bar(pressure_pa: Quantity) -> Quantity:
    """Convert a pressure from Pa to bar (as ``p / 1e5``, for arrays and CasADi too)."""
    return pressure_pa / 1e5
