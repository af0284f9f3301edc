"""The conventional automatic powertrain of thesis Fig. 1.3 / Chapter 5, assembled from parts.

engine ─ converter (pump | turbine) ─ gearbox ─ output_shaft ─ final_drive ─ drive_shaft
       ─ wheel ┬ brake
               └ tire ─ vehicle

:func:`wire_powertrain` owns these connections; :func:`build_powertrain` (the simulated
plant, also the driveline analysis's plant with a torque input on the crank) and the MPC's
reduced control model (:func:`ptctrl.mpc.control_model.control_model_plant`) are wired by
it. :func:`powertrain_value` reads a parameter of these parts with the declared default
of its component class.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

from ptctrl.errors import AssemblyError, ParameterError
from ptctrl.plant import Component, Plant, PlantBuilder
from ptctrl.plant.connectors import Port
from ptctrl.plant.converter import TorqueConverter
from ptctrl.plant.driveline import AutomaticGearbox, DiscBrake, Tire, Vehicle
from ptctrl.plant.library import IdealGear, Inertia, SpringDamper
from ptctrl.plant.parameters import ParameterSet, load_parameters, packaged_parameter_file
from ptctrl.sim import SolverOptions

__all__ = [
    "DRIVELINE_PARTS",
    "ENGINES",
    "JIT_AFTER_STEPS",
    "build_powertrain",
    "default_parameters",
    "engine_class",
    "mean_value_parameters",
    "powertrain_value",
    "solver_defaults",
    "wire_powertrain",
]

#: Engine variants :func:`build_powertrain` knows.
ENGINES = ("mvem", "multicycle")

#: The parts after the engine, crank to road: component name and class.
DRIVELINE_PARTS: tuple[tuple[str, type[Component]], ...] = (
    ("converter", TorqueConverter),
    ("gearbox", AutomaticGearbox),
    # the gearbox output shaft's inertia keeps its speed a state while a shift clutch
    # slips (a massless node between a slipping clutch and the shaft would only be held
    # by the shaft damper, and its power flow could flip at every event)
    ("output_shaft", Inertia),
    ("final_drive", IdealGear),
    ("drive_shaft", SpringDamper),
    ("wheel", Inertia),
    ("brake", DiscBrake),
    ("tire", Tire),
    ("vehicle", Vehicle),
)

#: The rotating shaft line from the converter to the wheel, in order (the brake and the
#: tire hang on the wheel, the vehicle on the tire).
_SHAFT_LINE = ("converter", "gearbox", "output_shaft", "final_drive", "drive_shaft", "wheel")

_PARAMETER_FILES = {
    "mvem": ("sedan_engine_mvem", "honda_crv_converter", "sedan_driveline"),
    "multicycle": ("sedan_engine_multicycle", "honda_crv_converter", "sedan_driveline"),
}


def engine_class(variant: str = "mvem") -> type[Component]:
    """The component class of engine ``variant`` (one of :data:`ENGINES`).

    Raises
    ------
    AssemblyError
        An unknown variant.
    """
    if variant == "mvem":
        from ptctrl.plant.engine import MeanValueEngine

        return MeanValueEngine
    if variant == "multicycle":
        from ptctrl.plant.engine.multicycle import MultiCycleEngine

        return MultiCycleEngine
    raise AssemblyError(f"unknown engine variant '{variant}'; known: {', '.join(ENGINES)}")


def _engine(variant: str) -> Component:
    cls: Any = engine_class(variant)
    if variant == "multicycle":
        # the powertrain starts at the declared idle speed (run starts settle from here,
        # see standstill.py)
        w_idle = powertrain_value({}, "engine.w_idle", variant)
        return cls("engine", w_start=w_idle, p_m_start=0.35e5)
    return cls("engine")


def _port(part: Component, name: str) -> Port:
    port = getattr(part, name, None)
    if not isinstance(port, Port):
        raise AssemblyError(f"powertrain part '{part.name}' has no port '{name}'")
    return port


def _ends(part: Component) -> tuple[Port, Port]:
    """Input and output flange of a part of the shaft line (the converter: pump, turbine)."""
    if isinstance(part, TorqueConverter):
        return part.pump, part.turbine
    return _port(part, "flange_a"), _port(part, "flange_b")


def wire_powertrain(
    b: PlantBuilder, parts: Mapping[str, Component], crank: Sequence[Component] = ()
) -> None:
    """Connect the powertrain's parts (added to ``b``) as drawn in the module docstring.

    Parameters
    ----------
    b
        The builder the parts were added to.
    parts
        Components by their place: ``"engine"`` and the names of :data:`DRIVELINE_PARTS`.
        A reduced model may put another component in a place (an inertia for the
        converter, an ideal gear for the gearbox, a rolling wheel for the tire) or leave
        out ``"drive_shaft"`` (its neighbours are then joined directly).
    crank
        Further components on the crank, each joined at its ``flange`` to the converter
        input (e.g. a torque source adding a disturbance to the engine torque).

    Raises
    ------
    AssemblyError
        A required part is missing, or a part lacks the port its place needs.
    """
    required = {"engine", *(n for n, _ in DRIVELINE_PARTS)} - {"drive_shaft"}
    missing = sorted(required - set(parts))
    if missing:
        raise AssemblyError(f"powertrain parts missing: {', '.join(missing)}")
    line = [_ends(parts[n]) for n in _SHAFT_LINE if n in parts]
    b.connect(_port(parts["engine"], "flange"), line[0][0])
    for part in crank:
        b.connect(_port(part, "flange"), line[0][0])
    for (_, out), (nxt, _) in itertools.pairwise(line):
        b.connect(out, nxt)
    wheel = line[-1][1]
    b.connect(wheel, _port(parts["brake"], "flange"))
    b.connect(wheel, _port(parts["tire"], "flange"))
    b.connect(_port(parts["tire"], "flange_t"), _port(parts["vehicle"], "flange"))


def build_powertrain(
    engine: str = "mvem",
    *,
    lockup: bool = True,
    converter_variant: str = "hybrid",
    crank: Sequence[Component] = (),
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
    crank
        Further components on the crank (see :func:`wire_powertrain`).

    Returns
    -------
    Plant
        Components ``engine``, those of ``crank``, ``converter``, ``gearbox``,
        ``output_shaft``, ``final_drive``, ``drive_shaft``, ``wheel``, ``brake``,
        ``tire``, ``vehicle``.
    """
    b = PlantBuilder()
    options: dict[str, dict[str, Any]] = {
        "converter": {"variant": converter_variant, "lockup": lockup}
    }
    parts = {"engine": b.add(_engine(engine))}
    for part in crank:
        b.add(part)
    for name, cls in DRIVELINE_PARTS:
        parts[name] = b.add(cls(name, **options.get(name, {})))
    wire_powertrain(b, parts, crank)
    return b.build()


def powertrain_value(params: Mapping[str, float], path: str, engine: str = "mvem") -> float:
    """The value of parameter ``path`` of :func:`build_powertrain`'s parts.

    Taken from ``params``, else the default declared by the part's component class (the
    engine's of variant ``engine``), so that no default is written twice.

    Raises
    ------
    ParameterError
        ``path`` names no parameter of the powertrain, or one without a value and
        without a declared default.
    """
    if path in params:
        return float(params[path])
    part, _, name = path.partition(".")
    classes = {"engine": engine_class(engine), **dict(DRIVELINE_PARTS)}
    if part not in classes:
        raise ParameterError(f"'{path}': the powertrain has no part '{part}'")
    decl = classes[part].parameter_declarations().get(name)
    if decl is None:
        raise ParameterError(f"'{path}': {classes[part].__name__} has no parameter '{name}'")
    if decl.default is None:
        raise ParameterError(f"'{path}': no value given and no declared default")
    return float(decl.default)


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


#: With ``solver_defaults(jit=True)``: the integration steps a mode of the mean-value
#: powertrain takes in the virtual machine before it is compiled. WLTC at 0.1 s samples
#: enters 44 mode combinations, most of them for a few shift transients; at 600 steps 10
#: of them earn their compile (20 functions, ~11 s of compiler CPU, against 84 and ~52 s
#: when every mode compiles on entry). Measured on the idle 2-core machine, cold
#: ``ptctrl simulate --cycle wltc``: 24.5 / 29.7 s (300 steps: 28.1-31.4 s; 150: 30.0 /
#: 34.1 s; every mode on entry in the foreground: 70 s); warm, the modes left in the
#: virtual machine cost ~25 % more CPU than all compiled (20-23 s against 16.6 s).
JIT_AFTER_STEPS = 600


def solver_defaults(engine: str = "mvem", *, jit: bool = False) -> SolverOptions:
    """Integrator settings for runs of the powertrain with ``engine``.

    ``jit=True`` (the command line's runs): the mean-value plant's busy modes compiled
    once they have taken :data:`JIT_AFTER_STEPS` steps, by the background compiler
    (``-O1``), while the run goes on in the virtual machine with the same numbers, so a
    first run on an empty cache costs little more than a warm one on a 2-core machine.
    The crank-angle engine is always compiled (below).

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
    if jit:
        return SolverOptions(
            rtol=1e-6,
            atol=1e-8,
            integrated_signals=fuel,
            jit=True,
            jit_after_steps=JIT_AFTER_STEPS,
            jit_flags=("-O1",),
            jit_background=True,
        )
    return SolverOptions(rtol=1e-6, atol=1e-8, integrated_signals=fuel)
