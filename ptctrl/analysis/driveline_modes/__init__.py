"""Driveline vibration analysis of the mean-value powertrain (thesis §6.2).

The powertrain of :func:`~ptctrl.powertrain.build_powertrain` is trimmed at steady cruise
in each gear on a flat road, with the lock-up clutch open and locked, and linearized
exactly with an engine-torque disturbance as input (a
:class:`~ptctrl.plant.library.TorqueSource` on the crank, see :func:`driveline_plant`). The
modes of each linear model are classified by where they keep their energy, and the
frequency response from engine torque to vehicle acceleration is what the driver feels.

Operating points
----------------
Gear ``g`` engaged, vehicle speed held (:data:`CRUISE_SPEEDS_KMH`, 15/30/50/80 km/h: the
engine turns 1350–2150 rpm), distance and height held (they are not in ``steady``: they
integrate the speed), brake released (``slip_forward`` with a zero command), the throttle
free (trimmed to hold the speed), spark at MBT (a fixed-point iteration on the engine's
``spark_mbt`` output, as the baseline controller commands it), Φ = 1, no EGR, and every
other state steady, the idle integrator included (it settles with the bypass closed). The
lock-up clutch is ``open`` or ``locked`` (capacity :data:`LOCKUP_CAPACITY`, far above the
transmitted torque). The stator is trimmed ``free`` and then ``locked``, and the first
consistent one is kept (free needs ``w_s ≥ 0``, locked ``τ_s ≥ 0``); every other guard of
the hybrid plant must hold too, so the hybrid plant would stay in the linearized modes.

Mode energies and damping sources
---------------------------------
For a mode ``x(t) = Re(v e^{λt})`` the stored energy (kinetic + potential of every
component, to second order about the operating point: ``E ≈ ½ δxᵀ H_E δx``) averages
``¼ vᴴ H_E v`` over a period. Its share in mode state ``i`` is
``Re(v̄_i (H_E v)_i) / vᴴ H_E v`` (the shares add up to 1; a state of a rigid group carries
the whole group, e.g. ``engine.w`` is crank + pump + turbine + gearbox when the converter
is locked). The net dissipated power of component ``c`` (dissipated minus supplied, so an
engine whose torque falls with speed damps) averages ``¼ vᴴ H_{P,c} v``, and the decay of
the mode's energy gives its damping ratio contribution
``ζ_c = vᴴ H_{P,c} v / (2 |λ| vᴴ H_E v)``; the sum matches ``ζ`` for the mechanical modes
(an energy estimate, exact for light damping). States that carry no energy (manifold
pressures and temperatures, the idle integrator) are thermodynamic or control states:
:attr:`DrivelineMode.participation` is the share of the mode's (dimensionless) participation
factors ``|w_i v_i|`` in the energy-carrying states, and a mode is *mechanical* when it
is at least :data:`MECHANICAL_PARTICIPATION`.

Which mode is the shuffle
-------------------------
The shuffle is the driveline's first torsional mode: the lowest-frequency oscillatory
mechanical mode with at least :data:`SHAFT_ENERGY_SHARE` of its energy in the drive-shaft
twist (``drive_shaft.phi_rel``). The energy criterion, not the frequency, separates it
from the locked converter's internal fluid/stator mode (1–1.3 Hz, all its energy in the
converter, undamped: at ``Q = 0`` with a co-rotating stator the fluid losses have zero
slope), from the engine's slow motion on the fluid coupling (open converter, little shaft
energy) and from wheel hop (25–28 Hz, mostly wheel and tire).

The mode that carries a tip-in to the vehicle is the oscillatory mechanical mode with the
largest *tip-in amplitude* ``2|r/λ|`` (``r`` the residue of ``a/τ_e`` at the pole): the
amplitude of that mode's oscillation in the vehicle acceleration after a unit step of
engine torque [m/s² per N·m] (:attr:`DrivelineCase.response_mode`).
"""

from __future__ import annotations

# the public names of the submodules (``__all__``)
from ptctrl.analysis.driveline_modes.cases import driveline_case, driveline_modes
from ptctrl.analysis.driveline_modes.constants import (
    ACCELERATION,
    CRUISE_SPEEDS_KMH,
    ENGINE_TORQUE,
    GEARS,
    LOCKUP_CAPACITY,
    LOCKUP_STATES,
    MECHANICAL_PARTICIPATION,
    SHAFT_ENERGY_SHARE,
    SHAFT_TWIST,
    default_omega,
)
from ptctrl.analysis.driveline_modes.estimate import TwoInertiaEstimate, two_inertia_estimate
from ptctrl.analysis.driveline_modes.modal import modal_analysis
from ptctrl.analysis.driveline_modes.operating_point import cruise_modes, cruise_operating_point
from ptctrl.analysis.driveline_modes.plant import driveline_parameters, driveline_plant
from ptctrl.analysis.driveline_modes.results import DrivelineAnalysis, DrivelineCase, DrivelineMode

__all__ = [
    "ACCELERATION",
    "CRUISE_SPEEDS_KMH",
    "ENGINE_TORQUE",
    "GEARS",
    "LOCKUP_CAPACITY",
    "LOCKUP_STATES",
    "MECHANICAL_PARTICIPATION",
    "SHAFT_ENERGY_SHARE",
    "SHAFT_TWIST",
    "DrivelineAnalysis",
    "DrivelineCase",
    "DrivelineMode",
    "TwoInertiaEstimate",
    "cruise_modes",
    "cruise_operating_point",
    "default_omega",
    "driveline_case",
    "driveline_modes",
    "driveline_parameters",
    "driveline_plant",
    "modal_analysis",
    "two_inertia_estimate",
]
