"""The conventional automatic powertrain of thesis Fig. 1.3 / Chapter 5, assembled from parts.

engine ─ converter (pump | turbine) ─ gearbox ─ output_shaft ─ final_drive ─ drive_shaft
       ─ wheel ┬ brake
               └ tire ─ vehicle
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ptctrl.errors import AssemblyError
from ptctrl.plant import Component, Plant, PlantBuilder
from ptctrl.plant.converter import TorqueConverter
from ptctrl.plant.driveline import AutomaticGearbox, DiscBrake, Tire, Vehicle
from ptctrl.plant.library import IdealGear, Inertia, SpringDamper
from ptctrl.plant.parameters import ParameterSet, load_parameters, packaged_parameter_file
from ptctrl.sim import SolverOptions

__all__ = [
    "ENGINES",
    "build_powertrain",
    "default_parameters",
    "mean_value_parameters",
    "solver_defaults",
]

#: Engine variants :func:`build_powertrain` knows.
ENGINES = ("mvem", "multicycle")

_PARAMETER_FILES = {
    "mvem": ("sedan_engine_mvem", "honda_crv_converter", "sedan_driveline"),
    "multicycle": ("sedan_engine_multicycle", "honda_crv_converter", "sedan_driveline"),
}


def _engine(variant: str) -> Component:
    if variant == "mvem":
        from ptctrl.plant.engine import MeanValueEngine

        return MeanValueEngine("engine")
    if variant == "multicycle":
        from ptctrl.plant.engine.multicycle import MultiCycleEngine

        # the powertrain starts at idle (run starts settle from here, see standstill.py)
        return MultiCycleEngine("engine", w_start=750 * math.pi / 30, p_m_start=0.35e5)
    raise AssemblyError(f"unknown engine variant '{variant}'; known: {', '.join(ENGINES)}")


def build_powertrain(
    engine: str = "mvem", *, lockup: bool = True, converter_variant: str = "hybrid"
) -> Plant:
    """Assemble the powertrain.

    Parameters
    ----------
    engine
        Engine variant (one of :data:`ENGINES`); every variant has one output flange.
    lockup
        Give the converter its lock-up clutch (input ``converter.lockup_capacity``).
    converter_variant
        ``"hybrid"`` (exact modes, for simulation) or ``"smooth"`` (for MPC models).

    Returns
    -------
    Plant
        Components ``engine``, ``converter``, ``gearbox``, ``output_shaft``, ``final_drive``,
        ``drive_shaft``,
        ``wheel``, ``brake``, ``tire``, ``vehicle``.
    """
    b = PlantBuilder()
    eng = b.add(_engine(engine))
    tc = b.add(TorqueConverter("converter", variant=converter_variant, lockup=lockup))
    gearbox = b.add(AutomaticGearbox("gearbox"))
    output_shaft = b.add(Inertia("output_shaft"))
    final_drive = b.add(IdealGear("final_drive"))
    shaft = b.add(SpringDamper("drive_shaft"))
    wheel = b.add(Inertia("wheel"))
    brake = b.add(DiscBrake("brake"))
    tire = b.add(Tire("tire"))
    vehicle = b.add(Vehicle("vehicle"))
    b.connect(eng.flange, tc.pump)  # type: ignore[attr-defined]
    b.connect(tc.turbine, gearbox.flange_a)
    # the gearbox output shaft's inertia keeps its speed a state while a shift clutch
    # slips (a massless node between a slipping clutch and the shaft would only be held
    # by the shaft damper, and its power flow could flip at every event)
    b.connect(gearbox.flange_b, output_shaft.flange_a)
    b.connect(output_shaft.flange_b, final_drive.flange_a)
    b.connect(final_drive.flange_b, shaft.flange_a)
    b.connect(shaft.flange_b, wheel.flange_a)
    b.connect(wheel.flange_b, brake.flange)
    b.connect(wheel.flange_b, tire.flange)
    b.connect(tire.flange_t, vehicle.flange)
    return b.build()


def default_parameters(
    engine: str = "mvem", overrides: Mapping[str, float] | None = None
) -> ParameterSet:
    """The sedan's parameter set (thesis Tables 3.1, 3.3, 3.4, 4.1, 5.1) for ``engine``."""
    if engine not in _PARAMETER_FILES:
        raise AssemblyError(f"unknown engine variant '{engine}'; known: {', '.join(ENGINES)}")
    merged = ParameterSet()
    for name in _PARAMETER_FILES[engine]:
        merged = merged.merged(load_parameters(packaged_parameter_file(name)))
    return merged.with_overrides(dict(overrides or {})) if overrides else merged


def mean_value_parameters(values: Mapping[str, float]) -> ParameterSet:
    """The mean-value powertrain of the car described by ``values`` (either engine):
    the mean-value engine's calibration with every converter, driveline and vehicle value
    of ``values`` — what a mean-value model of a multi-cycle plant is built from."""
    shared = {k: v for k, v in dict(values).items() if not k.startswith("engine.")}
    return default_parameters("mvem", shared)


def solver_defaults(engine: str = "mvem") -> SolverOptions:
    """Integrator settings for runs of the powertrain with ``engine``.

    rtol 1e-6 (what the KPIs tolerate). The crank-angle engine: rtol 1e-5 (on UDDS
    15–75 s fuel moves by 2e-5 relative, speed RMS error not at all, energy residual
    2e-6, against rtol 1e-6; 9 % faster), JIT-compiled integrators (it visits many mode
    combinations, each loaded from the disk cache after its first compilation) and
    Adams–Moulton: its fastest eigenvalues (~7e3 1/s) are well inside Adams's stability
    region at the steps the combustion needs anyway, and BDF's Newton iteration stalled
    on the burning cylinder.
    """
    if engine not in _PARAMETER_FILES:
        raise AssemblyError(f"unknown engine variant '{engine}'; known: {', '.join(ENGINES)}")
    # the fuel KPI integrates the fuel flow exactly: the crank-angle engine's pulses once
    # per induction stroke, which samples at 0.1 s alias by a few % (+3.3 % on a 10 s
    # part-load launch)
    fuel = ("engine.fuel_rate",)
    if engine == "multicycle":
        return SolverOptions(
            rtol=1e-5, atol=1e-7, jit=True, method="adams", integrated_signals=fuel
        )
    return SolverOptions(rtol=1e-6, atol=1e-8, integrated_signals=fuel)
