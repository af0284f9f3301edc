"""Two-inertia estimate of the locked shuffle frequency."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TwoInertiaEstimate:
    """Shuffle frequency of the locked driveline as two inertias on the drive shaft.

    Inertias reflected to the wheel: engine side ``J1 = (J_e + I_p + I_t)(n i)² + J_o i²``
    (crank, pump, turbine through gear ratio ``n`` and final drive ``i``; gearbox output
    shaft through ``i``), vehicle side ``J2 = J_w + m r²``. ``f = √(k (J1 + J2)/(J1 J2))/2π``.

    Attributes
    ----------
    J_engine, J_vehicle
        ``J1``, ``J2`` [kg·m²] at the wheel.
    k_shaft
        Drive-shaft stiffness [N·m/rad].
    k_tire
        Tire tangential stiffness at the wheel ``r² F_z μ/(σ ζ₀)`` [N·m/rad] (slope of the
        force law at zero deflection).
    frequency_hz
        With the drive shaft alone (rigid tire) [Hz].
    series_frequency_hz
        With the drive shaft and the tire stiffness in series [Hz].
    """

    J_engine: float
    J_vehicle: float
    k_shaft: float
    k_tire: float
    frequency_hz: float
    series_frequency_hz: float


def two_inertia_estimate(params: Mapping[str, float], gear: str) -> TwoInertiaEstimate:
    """:class:`TwoInertiaEstimate` of the locked converter in ``gear`` (``params`` by path,
    complete, e.g. :func:`driveline_parameters`)."""
    v = params
    n, i = float(v[f"gearbox.ratio_{gear}"]), float(v["final_drive.ratio"])
    j_crank = float(v["engine.J"]) + float(v["converter.I_p"]) + float(v["converter.I_t"])
    j1 = j_crank * (n * i) ** 2 + float(v["output_shaft.J"]) * i**2
    r = float(v["tire.r"])
    j2 = float(v["wheel.J"]) + float(v["vehicle.m"]) * r**2
    k = float(v["drive_shaft.c"])
    slip_stiffness = float(v["tire.F_z"]) * float(v["tire.mu"]) / float(v["tire.zeta0"])
    k_t = r**2 * slip_stiffness / float(v["tire.sigma"])
    k_s = k * k_t / (k + k_t)
    inv = (j1 + j2) / (j1 * j2)
    return TwoInertiaEstimate(
        j1,
        j2,
        k,
        k_t,
        float(np.sqrt(k * inv) / (2 * np.pi)),
        float(np.sqrt(k_s * inv) / (2 * np.pi)),
    )
