"""The analysis: trim, linearize and analyse one gear and lock-up state, and all of them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ptctrl.analysis.driveline_modes.constants import (
    ACCELERATION,
    CRUISE_SPEEDS_KMH,
    ENGINE_TORQUE,
    GEARS,
    LOCKUP_STATES,
    default_omega,
)
from ptctrl.analysis.driveline_modes.estimate import two_inertia_estimate
from ptctrl.analysis.driveline_modes.modal import modal_analysis
from ptctrl.analysis.driveline_modes.operating_point import cruise_operating_point
from ptctrl.analysis.driveline_modes.plant import (
    driveline_parameters,
    driveline_plant,
    parameter_values,
)
from ptctrl.analysis.driveline_modes.results import DrivelineAnalysis, DrivelineCase
from ptctrl.errors import PtctrlError
from ptctrl.linearize.frequency import frequency_response
from ptctrl.linearize.linearize import linearize
from ptctrl.plant import Plant

# outputs of the linear models: the acceleration, and the shaft torque and engine speed
_OUTPUTS = (ACCELERATION, "drive_shaft.tau", "engine.w")


def driveline_case(
    plant: Plant,
    params: Mapping[str, float],
    gear: str,
    lockup: str,
    speed_kmh: float,
    *,
    omega: np.ndarray | None = None,
    spark: float | str = "mbt",
) -> DrivelineCase:
    """Trim, linearize and analyse one gear and lock-up state (see :class:`DrivelineCase`)."""
    op = cruise_operating_point(plant, params, gear, lockup, speed_kmh, spark=spark)
    model = linearize(plant, op, inputs=[ENGINE_TORQUE], outputs=list(_OUTPUTS))
    modes = modal_analysis(plant, model)
    grid = default_omega() if omega is None else np.asarray(omega, dtype=float)
    response = frequency_response(
        model, ACCELERATION, ENGINE_TORQUE, grid, name=f"gear {gear}, {lockup}"
    )
    return DrivelineCase(
        gear,
        lockup,
        float(speed_kmh),
        op,
        model,
        modes,
        response,
        two_inertia_estimate(parameter_values(plant, params), gear),
    )


def driveline_modes(
    params: Mapping[str, float] | None = None,
    *,
    gears: Sequence[str] = GEARS,
    lockup_states: Sequence[str] = LOCKUP_STATES,
    speeds_kmh: Mapping[str, float] | None = None,
    omega: np.ndarray | None = None,
    spark: float | str = "mbt",
    plant: Plant | None = None,
) -> DrivelineAnalysis:
    """Driveline modes of the MVEM powertrain at cruise per gear and lock-up state.

    Parameters
    ----------
    params
        Parameter overrides by path (on the sedan defaults, :func:`driveline_parameters`).
    gears
        Gears to analyse (default ``"1"`` … ``"4"``).
    lockup_states
        ``"open"`` and/or ``"locked"``.
    speeds_kmh
        Cruise speed per gear [km/h] (default :data:`CRUISE_SPEEDS_KMH`).
    omega
        Frequency grid [rad/s] (default :func:`default_omega`).
    spark
        Spark advance [rad] or ``"mbt"``.
    plant
        A pre-built :func:`driveline_plant` (reuses its assembled modes).

    Returns
    -------
    DrivelineAnalysis
    """
    values = driveline_parameters(params)
    plant = plant or driveline_plant()
    speeds = dict(CRUISE_SPEEDS_KMH) | dict(speeds_kmh or {})
    grid = default_omega() if omega is None else np.asarray(omega, dtype=float)
    cases = {}
    for gear in gears:
        gear = str(gear)
        if gear not in speeds:
            raise PtctrlError(f"no cruise speed for gear {gear}")
        for lockup in lockup_states:
            cases[(gear, lockup)] = driveline_case(
                plant, values, gear, lockup, speeds[gear], omega=grid, spark=spark
            )
    overrides = {k: float(v) for k, v in (params or {}).items()}
    return DrivelineAnalysis(cases, grid, overrides)
