"""The analysis plant (the MVEM powertrain with an engine-torque input) and its parameters."""

from __future__ import annotations

from collections.abc import Mapping

from ptctrl.plant import Plant
from ptctrl.plant.library import TorqueSource
from ptctrl.plant.parameters import ParameterSet
from ptctrl.powertrain.builder import build_powertrain, default_parameters


def driveline_plant() -> Plant:
    """The mean-value powertrain with an engine-torque disturbance input on the crank.

    :func:`~ptctrl.powertrain.build_powertrain` (``engine="mvem", lockup=True``, hybrid
    converter: the lock-up and stator modes are what the analysis switches) with a
    :class:`~ptctrl.plant.library.TorqueSource` ``engine_torque`` on the crank, whose
    input :data:`ENGINE_TORQUE` adds to the engine's own torque (0 at the operating points).

    Returns
    -------
    Plant
    """
    return build_powertrain(
        "mvem", lockup=True, converter_variant="hybrid", crank=(TorqueSource("engine_torque"),)
    )


def driveline_parameters(overrides: Mapping[str, float] | None = None) -> ParameterSet:
    """The sedan's MVEM parameter set with ``overrides`` (a file's set keeps its origins)."""
    base = default_parameters("mvem")
    if not overrides:
        return base
    if isinstance(overrides, ParameterSet):
        return base.merged(overrides)
    return base.with_overrides(dict(overrides))


def parameter_values(plant: Plant, params: Mapping[str, float]) -> dict[str, float]:
    """Every parameter of ``plant`` by path: ``params`` over the declared defaults [SI]."""
    p = plant.parameter_vector(params)
    return dict(zip(plant.parameter_names, map(float, p), strict=True))
