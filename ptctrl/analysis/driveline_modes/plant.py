"""The analysis plant (the MVEM powertrain with an engine-torque input) and its parameters."""

from __future__ import annotations

from collections.abc import Mapping

from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.converter import TorqueConverter
from ptctrl.plant.driveline import AutomaticGearbox, DiscBrake, Tire, Vehicle
from ptctrl.plant.library import IdealGear, Inertia, SpringDamper, TorqueSource
from ptctrl.plant.parameters import ParameterSet
from ptctrl.powertrain.builder import default_parameters


def driveline_plant() -> Plant:
    """The mean-value powertrain with an engine-torque disturbance input on the crank.

    The components, connections and parameters are those of
    :func:`~ptctrl.powertrain.build_powertrain` (``engine="mvem", lockup=True``, hybrid
    converter: the lock-up and stator modes are what the analysis switches) plus a
    :class:`~ptctrl.plant.library.TorqueSource` ``engine_torque`` on the engine flange, whose
    input :data:`ENGINE_TORQUE` adds to the engine's own torque (0 at the operating points).

    Returns
    -------
    Plant
    """
    from ptctrl.plant.engine import MeanValueEngine

    b = PlantBuilder()
    eng = b.add(MeanValueEngine("engine"))
    disturbance = b.add(TorqueSource("engine_torque"))
    tc = b.add(TorqueConverter("converter", variant="hybrid", lockup=True))
    gearbox = b.add(AutomaticGearbox("gearbox"))
    output_shaft = b.add(Inertia("output_shaft"))
    final_drive = b.add(IdealGear("final_drive"))
    shaft = b.add(SpringDamper("drive_shaft"))
    wheel = b.add(Inertia("wheel"))
    brake = b.add(DiscBrake("brake"))
    tire = b.add(Tire("tire"))
    vehicle = b.add(Vehicle("vehicle"))
    b.connect(eng.flange, tc.pump)
    b.connect(disturbance.flange, tc.pump)
    b.connect(tc.turbine, gearbox.flange_a)
    b.connect(gearbox.flange_b, output_shaft.flange_a)
    b.connect(output_shaft.flange_b, final_drive.flange_a)
    b.connect(final_drive.flange_b, shaft.flange_a)
    b.connect(shaft.flange_b, wheel.flange_a)
    b.connect(wheel.flange_b, brake.flange)
    b.connect(wheel.flange_b, tire.flange)
    b.connect(tire.flange_t, vehicle.flange)
    return b.build()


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
