"""Channel names, analysed gears and lock-up states, cruise speeds, mode criteria and the
default frequency grid of the driveline analysis."""

from __future__ import annotations

import numpy as np

#: Input of the analysis plant: a torque added to the engine's on the crank [N·m].
ENGINE_TORQUE = "engine_torque.tau"
#: Output whose response the driver feels: vehicle acceleration [m/s²].
ACCELERATION = "vehicle.a"
#: Mode state of the drive-shaft twist [rad].
SHAFT_TWIST = "drive_shaft.phi_rel"
#: Gears analysed.
GEARS: tuple[str, ...] = ("1", "2", "3", "4")
#: Lock-up clutch states analysed (``converter.lockup`` modes).
LOCKUP_STATES: tuple[str, ...] = ("open", "locked")
#: Cruise speed of each gear [km/h]: the engine at 1350–2150 rpm (sedan defaults).
CRUISE_SPEEDS_KMH: dict[str, float] = {"1": 15.0, "2": 30.0, "3": 50.0, "4": 80.0}
#: Lock-up clutch capacity while locked [N·m]: only its guards see it (cap ≥ |τ_lockup|).
LOCKUP_CAPACITY = 500.0
#: Smallest drive-shaft share of a mode's energy for the shuffle (see the package docstring).
SHAFT_ENERGY_SHARE = 0.15
#: Smallest participation of the energy-carrying states for a mechanical mode.
MECHANICAL_PARTICIPATION = 0.5


def default_omega() -> np.ndarray:
    """Frequency grid of the responses: 0.05–50 Hz, 400 points [rad/s]."""
    return 2.0 * np.pi * np.logspace(np.log10(0.05), np.log10(50.0), 400)
