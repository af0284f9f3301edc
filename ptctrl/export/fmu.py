"""FMI 2.0 model-exchange FMUs of an assembled plant in one mode combination.

:func:`export_fmu` turns the ODE ``ẋ = f(x, u, p)`` of one mode combination of a
:class:`~ptctrl.plant.plant.Plant` (and its named signals as outputs) into a
self-contained FMU that any FMI 2.0 importer (FMPy, Simulink, Dymola, OpenModelica, ...)
integrates with its own solver:

1. CasADi's code generator writes C for the right-hand side, the outputs and their
   forward directional derivatives (``<id>_model.c``);
2. a hand-written FMI 2.0 wrapper (:data:`WRAPPER_C`, ``<id>_fmi2.c``) implements the
   standard ``fmi2`` functions on top of it (instantiate, set-up/enter/exit
   initialization, get/set real, set time, set/get continuous states, derivatives,
   event indicators (none), completed integrator step, FMU state get/set/serialize,
   directional derivatives, terminate, reset, free);
3. ``modelDescription.xml`` names every variable by its ptctrl path: parameters
   (``converter.A``, causality ``parameter``), states (``converter.w_p``), their
   derivatives (``der(converter.w_p)``), inputs (``pump_torque.tau``) and outputs (every
   other signal, ``converter.tau_s``), with units and the structural dependencies of
   outputs and derivatives on states and inputs (from the Jacobian sparsity);
4. gcc (or ``$CC``) compiles ``binaries/<platform>/<id>.so`` against the FMI 2.0 headers
   shipped with FMPy (or the folder in ``$PTCTRL_FMI2_INCLUDE``), and everything is
   zipped into the ``.fmu`` (sources included under ``sources/``).

Value references are contiguous: parameters ``0..n_p-1``, then states, derivatives,
inputs and outputs, each block in the order of the plant's DAE.

Why not ``casadi.DaeBuilder.export_fmu``: in CasADi 3.8 it writes FMI **3.0** FMUs only,
is marked experimental, and needs the model as a ``DaeBuilder``; ptctrl's plants are
named ``ca.Function`` DAEs and the target here is FMI 2.0, which more tools import.

Limits: one mode combination per FMU (guards are not evaluated: the FMU has no event
indicators, so a clutch that would lock stays as exported); the mode must be an explicit
ODE (every algebraic variable eliminated, which ptctrl's assembler does for the
converter and powertrain modes), because CasADi cannot generate C for its Newton solver.
Parameters have variability ``fixed`` (set them before ``fmi2ExitInitializationMode``).
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ptctrl.errors import PtctrlError

if TYPE_CHECKING:
    from ptctrl.plant.dae import ModeDae
    from ptctrl.plant.plant import Plant

__all__ = [
    "FMI2_FUNCTIONS",
    "WRAPPER_C",
    "FmuExport",
    "FmuExportError",
    "export_fmu",
    "fmi2_include_dir",
    "signal_unit",
]

#: FMI 2.0 functions every exported binary exports (common and model-exchange API).
FMI2_FUNCTIONS = (
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
)

_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_CONFIG_HEADER = "ptctrl_fmu_config.h"
_STRUCTURED_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class FmuExportError(PtctrlError):
    """An FMU cannot be exported: a DAE mode, no compiler, no FMI headers, a build error."""


# -- environment ------------------------------------------------------------------------------
def fmi2_include_dir() -> Path:
    """Folder with the FMI 2.0 headers (``fmi2Functions.h`` and the two it includes).

    ``$PTCTRL_FMI2_INCLUDE`` if set, else the ``c-code`` folder of the installed FMPy
    package (found without importing it).

    Raises
    ------
    FmuExportError
        Neither has the three headers.
    """
    env = os.environ.get("PTCTRL_FMI2_INCLUDE")
    candidates: list[Path] = [Path(env)] if env else []
    spec = importlib.util.find_spec("fmpy")
    if spec is not None and spec.submodule_search_locations:
        for location in spec.submodule_search_locations:
            candidates.append(Path(location) / "c-code")
    for folder in candidates:
        if all((folder / h).is_file() for h in _HEADERS):
            return folder
    where = ", ".join(str(c) for c in candidates) or "nowhere (fmpy is not installed)"
    raise FmuExportError(
        f"the FMI 2.0 headers {', '.join(_HEADERS)} were not found (looked in {where}); "
        "install FMPy (pip install 'ptctrl[fmu]') or set PTCTRL_FMI2_INCLUDE to their folder"
    )


def _platform() -> tuple[str, str, list[str]]:
    """FMI 2.0 platform folder, shared-library suffix and extra link flags of this host."""
    machine = platform.machine().lower()
    if machine not in ("x86_64", "amd64", "arm64", "aarch64"):
        raise FmuExportError(f"FMU export supports 64-bit hosts only, not '{machine}'")
    if sys.platform.startswith("linux"):
        if machine not in ("x86_64", "amd64"):
            raise FmuExportError(
                "FMI 2.0 defines no platform folder for 64-bit ARM Linux (only linux64 = x86-64)"
            )
        return "linux64", ".so", ["-Wl,--no-undefined"]
    if sys.platform == "darwin":
        return "darwin64", ".dylib", []
    raise FmuExportError(
        f"FMU export builds with a gcc-compatible compiler on Linux and macOS; '{sys.platform}' "
        "is not supported"
    )


def _find_compiler(compiler: str | None) -> str:
    """``compiler`` if given (it must exist), else ``$CC``, ``gcc`` or ``cc`` from PATH."""
    candidates = [compiler] if compiler else [os.environ.get("CC"), "gcc", "cc"]
    for name in candidates:
        if name and shutil.which(name):
            return str(shutil.which(name))
    tried = ", ".join(n for n in candidates if n)
    raise FmuExportError(f"no C compiler found (tried {tried}); install gcc or set CC")


# -- units ----------------------------------------------------------------------------------
def signal_unit(plant: Plant, path: str) -> str | None:
    """SI unit of a state, algebraic variable, port variable or input of ``plant``.

    ``"converter.w_p"`` (a declared variable), ``"converter.pump.w"`` (a flange's across
    variable), ``"pump_torque.tau"`` (an input); ``None`` when the path declares none.
    """
    if path in plant.input_units:
        return plant.input_units[path]
    component, _, rest = path.partition(".")
    comp = plant.components.get(component)
    if comp is None:
        return None
    if rest in comp.variables:
        return comp.variables[rest].unit
    port_name, _, var = rest.partition(".")
    port = comp.ports.get(port_name)
    if port is None:
        return None
    if not var:
        return getattr(port, "unit", None)
    if var in ("w", "v"):
        return getattr(port, "across_unit", None)
    if var in ("tau", "f"):
        return getattr(port, "through_unit", None)
    return None


# -- result -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class FmuExport:
    """What :func:`export_fmu` wrote.

    Attributes
    ----------
    path
        The ``.fmu`` file.
    model_identifier
        Name of the binary and prefix of the generated C symbols.
    guid
        GUID of the model description (a hash of the model: the same plant, mode,
        start values and ptctrl/CasADi versions give the same GUID).
    modes
        The exported mode combination.
    parameters, states, inputs, outputs
        Variable names in value-reference order of each block.
    value_references
        Value reference of every variable by name (derivatives as ``der(<state>)``).
    ignored_guards
        Mode changes the FMU does not make (``"converter.stator -> free"``).
    skipped_outputs
        Signals left out of the default outputs because a parameter has the same path.
    platform
        Binary folder (``"linux64"``).
    """

    path: Path
    model_identifier: str
    guid: str
    modes: dict[str, str]
    parameters: tuple[str, ...]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    value_references: dict[str, int] = field(repr=False)
    ignored_guards: tuple[str, ...] = ()
    skipped_outputs: tuple[str, ...] = ()
    platform: str = ""

    def to_json_dict(self) -> dict[str, Any]:
        """Plain-data summary (for JSON)."""
        return {
            "path": str(self.path),
            "model_identifier": self.model_identifier,
            "guid": self.guid,
            "fmi_version": "2.0",
            "fmi_type": "ModelExchange",
            "platform": self.platform,
            "modes": dict(self.modes),
            "parameters": list(self.parameters),
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "ignored_guards": list(self.ignored_guards),
            "skipped_outputs": list(self.skipped_outputs),
        }


# -- the model's C code ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _Model:
    identifier: str
    dae: ModeDae
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: tuple[str, ...]
    outputs: tuple[str, ...]
    ode: ca.Function
    out: ca.Function
    fwd: ca.Function
    dx_deps: tuple[tuple[int, ...], ...]  # per derivative: indices into [x; u]
    y_deps: tuple[tuple[int, ...], ...]


def _functions(identifier: str, dae: ModeDae, outputs: Sequence[str]) -> _Model:
    idx = [dae.signal_names.index(n) for n in outputs]
    x, u, p = dae.x, dae.u, dae.p
    xdot = ca.densify(dae.ode_expr)
    y = ca.densify(dae.signal_expr[idx]) if idx else ca.SX(0, 1)
    xu = ca.vertcat(x, u)
    seed_x = ca.SX.sym("seed_x", x.numel())
    seed_u = ca.SX.sym("seed_u", u.numel())
    seed = ca.vertcat(seed_x, seed_u)
    d_xdot = ca.densify(ca.jtimes(xdot, xu, seed)) if xu.numel() else ca.SX.zeros(xdot.shape)
    d_y = ca.densify(ca.jtimes(y, xu, seed)) if xu.numel() and y.numel() else ca.SX.zeros(y.shape)
    ode = ca.Function(f"{identifier}_ode", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])
    out = ca.Function(f"{identifier}_outputs", [x, u, p], [y], ["x", "u", "p"], ["y"])
    fwd = ca.Function(
        f"{identifier}_fwd",
        [x, u, p, seed_x, seed_u],
        [d_xdot, d_y],
        ["x", "u", "p", "seed_x", "seed_u"],
        ["d_xdot", "d_y"],
    )

    def deps(expr: ca.SX) -> tuple[tuple[int, ...], ...]:
        if expr.numel() == 0:
            return ()
        if xu.numel() == 0:
            return tuple(() for _ in range(expr.numel()))
        sp = ca.jacobian_sparsity(expr, xu)
        rows, cols = sp.get_triplet()
        out_deps: list[list[int]] = [[] for _ in range(expr.numel())]
        for r, c in zip(rows, cols, strict=True):
            out_deps[r].append(c)
        return tuple(tuple(sorted(d)) for d in out_deps)

    return _Model(
        identifier=identifier,
        dae=dae,
        states=dae.x_names,
        inputs=dae.u_names,
        parameters=dae.p_names,
        outputs=tuple(outputs),
        ode=ode,
        out=out,
        fwd=fwd,
        dx_deps=deps(xdot),
        y_deps=deps(y),
    )


def _c_double(value: float) -> str:
    if not math.isfinite(value):
        raise FmuExportError(f"start value {value!r} is not finite")
    text = repr(float(value))
    return text if any(ch in text for ch in ".eE") else f"{text}.0"


def _c_array(name: str, values: Sequence[float]) -> str:
    body = ", ".join(_c_double(v) for v in values) if len(values) else "0.0"
    return f"static const double {name}[PTCTRL_DIM({len(values)})] = {{{body}}};"


def _c_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _c_names(name: str, values: Sequence[str]) -> str:
    body = ", ".join(_c_string(v) for v in values) if values else '""'
    return f"static const char *{name}[PTCTRL_DIM({len(values)})] = {{{body}}};"


def _config_header(
    model: _Model,
    guid: str,
    x0: np.ndarray,
    u0: np.ndarray,
    p0: np.ndarray,
    nominal: np.ndarray,
) -> str:
    mid = model.identifier
    lines = [
        "/* Generated by ptctrl.export.fmu: sizes, start values and the model functions. */",
        "#ifndef PTCTRL_FMU_CONFIG_H",
        "#define PTCTRL_FMU_CONFIG_H",
        f'#include "{mid}_model.h"',
        f"#define PTCTRL_GUID {_c_string(guid)}",
        f"#define PTCTRL_MODEL_IDENTIFIER {_c_string(mid)}",
        f"#define PTCTRL_NX {len(model.states)}",
        f"#define PTCTRL_NU {len(model.inputs)}",
        f"#define PTCTRL_NP {len(model.parameters)}",
        f"#define PTCTRL_NY {len(model.outputs)}",
        "#define PTCTRL_DIM(n) ((n) > 0 ? (n) : 1)",
        f"#define PTCTRL_ODE {mid}_ode",
        f"#define PTCTRL_ODE_WORK {mid}_ode_work",
        f"#define PTCTRL_OUT {mid}_outputs",
        f"#define PTCTRL_OUT_WORK {mid}_outputs_work",
        f"#define PTCTRL_FWD {mid}_fwd",
        f"#define PTCTRL_FWD_WORK {mid}_fwd_work",
        _c_array("ptctrl_x_start", x0),
        _c_array("ptctrl_u_start", u0),
        _c_array("ptctrl_p_start", p0),
        _c_array("ptctrl_x_nominal", nominal),
        _c_names("ptctrl_x_names", model.states),
        _c_names("ptctrl_u_names", model.inputs),
        _c_names("ptctrl_p_names", model.parameters),
        _c_names("ptctrl_y_names", model.outputs),
        "#endif",
        "",
    ]
    return "\n".join(lines)


# -- model description ----------------------------------------------------------------------------
def _model_description(
    plant: Plant,
    model: _Model,
    *,
    guid: str,
    model_name: str,
    description: str,
    x0: np.ndarray,
    u0: np.ndarray,
    p0: np.ndarray,
    nominal: np.ndarray,
    sources: Sequence[str],
    experiment: tuple[float, float, float],
) -> tuple[str, dict[str, int]]:
    """``modelDescription.xml`` of ``model`` and the value reference of every variable.

    Variables in value-reference order: parameters (``fixed``, with the declared bounds;
    a ``positive`` parameter gets ``min = 0``, FMI bounds being inclusive), states,
    derivatives, inputs, outputs. Dependencies of outputs and derivatives are the
    structural nonzeros of their Jacobian w.r.t. states and inputs.
    """
    import ptctrl

    names = [
        *model.parameters,
        *model.states,
        *(f"der({n})" for n in model.states),
        *model.inputs,
        *model.outputs,
    ]
    structured = all(_STRUCTURED_NAME.match(n) for n in (*model.parameters, *model.states))
    structured = structured and all(
        _STRUCTURED_NAME.match(n) for n in (*model.inputs, *model.outputs)
    )
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model_name,
            "guid": guid,
            "description": description,
            "generationTool": f"ptctrl {ptctrl.__version__} (CasADi {ca.__version__})",
            "variableNamingConvention": "structured" if structured else "flat",
            "numberOfEventIndicators": "0",
        },
    )
    me = ET.SubElement(
        root,
        "ModelExchange",
        {
            "modelIdentifier": model.identifier,
            "needsExecutionTool": "false",
            "completedIntegratorStepNotNeeded": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "true",
        },
    )
    files = ET.SubElement(me, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", {"name": name})

    declarations = {info.path: info.declaration for info in plant.parameters}
    units: dict[str, str | None] = {n: declarations[n].unit for n in model.parameters}
    for n in (*model.states, *model.inputs, *model.outputs):
        units[n] = signal_unit(plant, n)
    for n in model.states:
        units[f"der({n})"] = _rate_unit(units[n])
    used = sorted({u for u in units.values() if u})
    if used:
        defs = ET.SubElement(root, "UnitDefinitions")
        for unit in used:
            ET.SubElement(defs, "Unit", {"name": unit})
    categories = ET.SubElement(root, "LogCategories")
    for name, doc in (
        ("logStatusError", "errors: bad calls, non-finite derivatives"),
        ("logAll", "every call (with debug logging on)"),
    ):
        ET.SubElement(categories, "Category", {"name": name, "description": doc})
    start, stop, tol = experiment
    ET.SubElement(
        root,
        "DefaultExperiment",
        {"startTime": repr(float(start)), "stopTime": repr(float(stop)), "tolerance": repr(tol)},
    )
    variables = ET.SubElement(root, "ModelVariables")
    vr = {name: i for i, name in enumerate(names)}

    def scalar(name: str, attrs: dict[str, str], real: dict[str, str], doc: str) -> None:
        element = ET.SubElement(
            variables,
            "ScalarVariable",
            {"name": name, "valueReference": str(vr[name]), "description": doc, **attrs},
        )
        unit = units.get(name)
        ET.SubElement(element, "Real", {"unit": unit, **real} if unit else real)

    for i, name in enumerate(model.parameters):
        decl = declarations[name]
        bounds: dict[str, str] = {}
        lower = max(decl.lower, 0.0) if decl.positive else decl.lower
        if math.isfinite(lower):
            bounds["min"] = repr(float(lower))
        if math.isfinite(decl.upper):
            bounds["max"] = repr(float(decl.upper))
        scalar(
            name,
            {"causality": "parameter", "variability": "fixed", "initial": "exact"},
            {**bounds, "start": repr(float(p0[i]))},
            decl.doc,
        )
    for i, name in enumerate(model.states):
        scalar(
            name,
            {"causality": "local", "variability": "continuous", "initial": "exact"},
            {"nominal": repr(float(nominal[i])), "start": repr(float(x0[i]))},
            "continuous state",
        )
    for name in model.states:
        scalar(
            f"der({name})",
            {"causality": "local", "variability": "continuous", "initial": "calculated"},
            {"derivative": str(vr[name] + 1)},
            f"time derivative of {name}",
        )
    for i, name in enumerate(model.inputs):
        scalar(
            name,
            {"causality": "input", "variability": "continuous"},
            {"start": repr(float(u0[i]))},
            "plant input",
        )
    for name in model.outputs:
        scalar(
            name,
            {"causality": "output", "variability": "continuous", "initial": "calculated"},
            {},
            "plant signal",
        )
    known = [*model.states, *model.inputs]  # columns of the dependency sparsity
    structure = ET.SubElement(root, "ModelStructure")

    def unknown(parent: ET.Element, name: str, deps: Sequence[int] | None) -> None:
        attrs = {"index": str(vr[name] + 1)}
        if deps is not None:
            attrs["dependencies"] = " ".join(str(vr[known[d]] + 1) for d in deps)
        ET.SubElement(parent, "Unknown", attrs)

    if model.outputs:
        outputs = ET.SubElement(structure, "Outputs")
        for name, deps in zip(model.outputs, model.y_deps, strict=True):
            unknown(outputs, name, deps)
    if model.states:
        derivatives = ET.SubElement(structure, "Derivatives")
        for name, deps in zip(model.states, model.dx_deps, strict=True):
            unknown(derivatives, f"der({name})", deps)
    initial = [f"der({n})" for n in model.states] + list(model.outputs)
    if initial:
        element = ET.SubElement(structure, "InitialUnknowns")
        for name in sorted(initial, key=lambda n: vr[n]):
            unknown(element, name, None)
    ET.indent(root, space="  ")
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
    return text + "\n", vr


def _rate_unit(unit: str | None) -> str | None:
    """Unit of the time derivative of a quantity in ``unit`` (``rad/s`` -> ``rad/s^2``)."""
    if not unit:
        return None
    if unit == "1":
        return "1/s"
    if unit.endswith("/s"):
        return f"{unit}^2"
    return f"{unit}/s"


# -- the export ---------------------------------------------------------------------------------
def _mode_state(plant: Plant, dae: ModeDae, x_full: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Mode state of a full state: the values themselves where the full state is
    consistent with the mode (bit-exact start values), else the kinetic-energy projection
    :meth:`Plant.project_state` (a clutch that is locked while its sides slip)."""
    if all(n in plant.state_names for n in dae.x_names):
        x = np.array([x_full[plant.state_names.index(n)] for n in dae.x_names])
        if np.array_equal(np.array(dae.expand(x, p)).ravel(), x_full):
            return x
    return plant.project_state(x_full, dae, p)


def _identifier(text: str) -> str:
    ident = re.sub(r"\W", "_", text, flags=re.ASCII).strip("_") or "model"
    return ident if not ident[0].isdigit() else f"m_{ident}"


def export_fmu(
    plant: Plant,
    path: str | os.PathLike[str],
    *,
    modes: Mapping[str, str] | None = None,
    params: Mapping[str, float] | None = None,
    x0: Mapping[str, float] | None = None,
    inputs: Mapping[str, float] | None = None,
    outputs: Sequence[str] | None = None,
    nominals: Mapping[str, float] | None = None,
    model_identifier: str | None = None,
    model_name: str | None = None,
    description: str | None = None,
    experiment: tuple[float, float, float] = (0.0, 1.0, 1e-6),
    compiler: str | None = None,
) -> FmuExport:
    """Export one mode combination of ``plant`` as an FMI 2.0 model-exchange FMU.

    Parameters
    ----------
    plant
        Assembled plant.
    path
        The ``.fmu`` file to write (folders are created).
    modes
        Mode combination (defaults for unnamed mode variables). The FMU stays in it.
    params
        Parameter start values by path (declared defaults for the rest); validated.
    x0
        Start values of states by full-state path (declared starts for the rest); a
        full state the mode contradicts is projected onto it as
        :meth:`Plant.project_state` does.
    inputs
        Start values of inputs by path (0 for the rest).
    outputs
        Signals exported as outputs (default: every signal that is not a state or an
        input of the mode, nor named like a parameter).
    nominals
        Nominal magnitudes of states by path (default 1), used by importers for
        absolute tolerances.
    model_identifier
        Name of the binary and C prefix (default: from the file name).
    model_name, description
        Texts of the model description.
    experiment
        Default experiment ``(start time, stop time, relative tolerance)``.
    compiler
        C compiler (default ``$CC``, then ``gcc``, then ``cc``).

    Returns
    -------
    FmuExport

    Raises
    ------
    FmuExportError
        The mode has algebraic variables, an unknown output or input name, no compiler
        or FMI headers, or the build fails (with the compiler's message).
    ParameterError, ModeError
        Invalid parameters, states or modes.
    """
    path = Path(path)
    if path.suffix.lower() != ".fmu":
        raise FmuExportError(f"{path}: an FMU file must end in .fmu")
    identifier = _identifier(model_identifier or path.stem)
    if identifier.startswith("fmi2"):
        raise FmuExportError(f"model identifier '{identifier}' must not start with 'fmi2'")
    dae = plant.dae(modes)
    if not dae.is_ode:
        raise FmuExportError(
            f"mode {dae.mode} has algebraic variables {list(dae.z_names)} that ptctrl could "
            "not eliminate; FMU export needs an explicit ODE (CasADi cannot generate C for "
            "the Newton solver of a nonlinear algebraic block)"
        )
    p0 = plant.parameter_vector(params)
    x_mode = _mode_state(plant, dae, plant.full_state(x0), p0)
    u_values = dict(inputs or {})
    unknown_inputs = sorted(set(u_values) - set(dae.u_names))
    if unknown_inputs:
        raise FmuExportError(f"unknown inputs {unknown_inputs}; inputs: {list(dae.u_names)}")
    u0 = np.array([float(u_values.get(n, 0.0)) for n in dae.u_names])
    skipped: tuple[str, ...] = ()
    if outputs is None:
        taken = {*dae.x_names, *dae.u_names}
        outputs = [n for n in dae.signal_names if n not in taken]
        # a signal named like a parameter cannot be a second FMU variable of that name
        skipped = tuple(n for n in outputs if n in dae.p_names)
        outputs = [n for n in outputs if n not in skipped]
    outputs = list(outputs)
    bad = [n for n in outputs if n not in dae.signal_names]
    if bad:
        raise FmuExportError(f"unknown outputs {bad}; signals: {list(dae.signal_names)}")
    clash = [n for n in outputs if n in dae.x_names or n in dae.u_names or n in dae.p_names]
    if clash or len(set(outputs)) != len(outputs):
        raise FmuExportError(
            f"outputs must be distinct and be no state, input or parameter name: {clash or outputs}"
        )
    nominal_values = dict(nominals or {})
    unknown_states = sorted(set(nominal_values) - set(dae.x_names))
    if unknown_states:
        raise FmuExportError(f"nominals of unknown states {unknown_states}")
    nominal = np.array([float(nominal_values.get(n, 1.0)) for n in dae.x_names])
    if np.any(~np.isfinite(nominal)) or np.any(nominal <= 0.0):
        raise FmuExportError("state nominals must be positive and finite")

    folder, suffix, link_flags = _platform()
    include = fmi2_include_dir()
    cc = _find_compiler(compiler)
    model = _functions(identifier, dae, outputs)
    mode_text = ", ".join(f"{k}={v}" for k, v in dae.modes) or "no modes"
    ignored = tuple(f"{comp}.{var} -> {target}" for comp, var, target in dae.guard_info)
    if description is None:
        description = f"ptctrl plant, one mode combination ({mode_text}); explicit ODE"
        if ignored:
            description += f"; mode changes not modelled: {', '.join(ignored)}"
        if skipped:
            description += f"; signals named like parameters, not exported: {', '.join(skipped)}"
    model_name = model_name or identifier
    sources = [f"{identifier}_fmi2.c", f"{identifier}_model.c"]

    with tempfile.TemporaryDirectory(prefix="ptctrl-fmu-") as tmp:
        build = Path(tmp)
        generator = ca.CodeGenerator(f"{identifier}_model.c", {"with_header": True})
        for fn in (model.ode, model.out, model.fwd):
            generator.add(fn)
        generator.generate(str(build) + os.sep)
        (build / sources[0]).write_text(WRAPPER_C)
        digest = hashlib.sha256()
        for name in (sources[1], f"{identifier}_model.h"):
            digest.update((build / name).read_bytes())
        draft, _ = _model_description(
            plant,
            model,
            guid="",
            model_name=model_name,
            description=description,
            x0=x_mode,
            u0=u0,
            p0=p0,
            nominal=nominal,
            sources=sources,
            experiment=experiment,
        )
        digest.update(draft.encode())
        digest.update(WRAPPER_C.encode())
        guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"
        xml, vr = _model_description(
            plant,
            model,
            guid=guid,
            model_name=model_name,
            description=description,
            x0=x_mode,
            u0=u0,
            p0=p0,
            nominal=nominal,
            sources=sources,
            experiment=experiment,
        )
        (build / _CONFIG_HEADER).write_text(_config_header(model, guid, x_mode, u0, p0, nominal))
        binary = build / f"{identifier}{suffix}"
        command = [
            cc,
            "-shared",
            "-fPIC",
            "-O2",
            "-std=c99",
            "-fvisibility=hidden",
            "-I",
            str(include),
            "-I",
            str(build),
            "-o",
            str(binary),
            *(str(build / s) for s in sources),
            *link_flags,
            "-lm",
        ]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            message = (done.stderr or done.stdout).strip().splitlines()
            raise FmuExportError(
                f"compiling the FMU failed ({' '.join(command[:1])}): " + " | ".join(message[-8:])
            )
        _check_exports(binary)
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", xml)
            fmu.write(binary, f"binaries/{folder}/{identifier}{suffix}")
            for name in (*sources, f"{identifier}_model.h", _CONFIG_HEADER):
                fmu.write(build / name, f"sources/{name}")
    return FmuExport(
        path=path,
        model_identifier=identifier,
        guid=guid,
        modes=dae.mode,
        parameters=model.parameters,
        states=model.states,
        inputs=model.inputs,
        outputs=model.outputs,
        value_references=vr,
        ignored_guards=ignored,
        skipped_outputs=skipped,
        platform=folder,
    )


def _check_exports(binary: Path) -> None:
    """Load the binary and check that it exports every FMI 2.0 function."""
    try:
        library = ctypes.CDLL(str(binary))
    except OSError as exc:
        raise FmuExportError(f"the compiled FMU binary cannot be loaded: {exc}") from None
    missing = [name for name in FMI2_FUNCTIONS if not hasattr(library, name)]
    if missing:
        raise FmuExportError(f"the FMU binary does not export {', '.join(missing)}")


#: The FMI 2.0 model-exchange wrapper (C99). It includes ``ptctrl_fmu_config.h``, which
#: :func:`export_fmu` generates with the sizes, start values and CasADi function names.
WRAPPER_C = r"""/*
 * FMI 2.0 model-exchange wrapper of a ptctrl plant in one mode combination.
 *
 * Written for ptctrl (ptctrl.export.fmu). The equations are CasADi-generated C
 * (<id>_model.c); sizes, start values and function names are in ptctrl_fmu_config.h.
 * Value references: parameters, states, state derivatives, inputs, outputs, each block
 * contiguous in that order, starting at 0.
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ptctrl_fmu_config.h"

#define NX PTCTRL_NX
#define NU PTCTRL_NU
#define NP PTCTRL_NP
#define NY PTCTRL_NY
#define VR_P 0
#define VR_X (VR_P + NP)
#define VR_DX (VR_X + NX)
#define VR_U (VR_DX + NX)
#define VR_Y (VR_U + NU)
#define VR_END (VR_Y + NY)
#define STATE_MAGIC 0x70746331u /* "ptc1" */

typedef enum {
    PHASE_INSTANTIATED,
    PHASE_INITIALIZATION,
    PHASE_EVENT,
    PHASE_CONTINUOUS,
    PHASE_TERMINATED
} Phase;

typedef struct {
    unsigned magic;
    int phase;
    double time;
    double x[PTCTRL_DIM(NX)];
    double u[PTCTRL_DIM(NU)];
    double p[PTCTRL_DIM(NP)];
} Snapshot;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    fmi2Boolean logging;
    Phase phase;
    double time;
    double x[PTCTRL_DIM(NX)];
    double u[PTCTRL_DIM(NU)];
    double p[PTCTRL_DIM(NP)];
    double dx[PTCTRL_DIM(NX)];
    double y[PTCTRL_DIM(NY)];
    double seed_x[PTCTRL_DIM(NX)];
    double seed_u[PTCTRL_DIM(NU)];
    double sens_dx[PTCTRL_DIM(NX)];
    double sens_y[PTCTRL_DIM(NY)];
    int dx_valid;
    int y_valid;
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
} Instance;

/* -- helpers ----------------------------------------------------------------------------- */
static void *allocate(const fmi2CallbackFunctions *cb, size_t n, size_t size) {
    if (cb->allocateMemory) return cb->allocateMemory(n ? n : 1, size ? size : 1);
    return calloc(n ? n : 1, size ? size : 1);
}

static void release(const fmi2CallbackFunctions *cb, void *ptr) {
    if (!ptr) return;
    if (cb->freeMemory) cb->freeMemory(ptr);
    else free(ptr);
}

static void say(const Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char text[1024];
    va_list ap;
    if (!c || !c->cb.logger) return;
    if (status == fmi2OK && !c->logging) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, text);
}

#define FAIL(c, ...) (say((c), fmi2Error, "logStatusError", __VA_ARGS__), fmi2Error)

static int check_phase(const Instance *c, const char *fn, unsigned allowed) {
    if (!c) return 0;
    if (allowed & (1u << c->phase)) return 1;
    say(c, fmi2Error, "logStatusError", "%s: not allowed in this state of the FMU", fn);
    return 0;
}

#define P_INST (1u << PHASE_INSTANTIATED)
#define P_INIT (1u << PHASE_INITIALIZATION)
#define P_EVENT (1u << PHASE_EVENT)
#define P_CONT (1u << PHASE_CONTINUOUS)
#define P_TERM (1u << PHASE_TERMINATED)
#define P_RUNNING (P_INIT | P_EVENT | P_CONT)
#define P_ANY (P_INST | P_RUNNING | P_TERM)

static void set_starts(Instance *c) {
    memcpy(c->x, ptctrl_x_start, sizeof c->x);
    memcpy(c->u, ptctrl_u_start, sizeof c->u);
    memcpy(c->p, ptctrl_p_start, sizeof c->p);
    c->time = 0.0;
    c->dx_valid = c->y_valid = 0;
}

static int eval_dx(Instance *c) {
    int i;
    if (c->dx_valid) return 0;
    c->arg[0] = c->x;
    c->arg[1] = c->u;
    c->arg[2] = c->p;
    c->res[0] = c->dx;
    if (PTCTRL_ODE(c->arg, c->res, c->iw, c->w, 0)) {
        say(c, fmi2Error, "logStatusError", "evaluating the right-hand side failed");
        return 1;
    }
    for (i = 0; i < NX; ++i) {
        if (!isfinite(c->dx[i])) {
            say(c, fmi2Error, "logStatusError", "der(%s) is not finite (%g) at t = %.17g",
                ptctrl_x_names[i], c->dx[i], c->time);
            return 1;
        }
    }
    c->dx_valid = 1;
    return 0;
}

static int eval_y(Instance *c) {
    if (c->y_valid) return 0;
    c->arg[0] = c->x;
    c->arg[1] = c->u;
    c->arg[2] = c->p;
    c->res[0] = c->y;
    if (PTCTRL_OUT(c->arg, c->res, c->iw, c->w, 0)) {
        say(c, fmi2Error, "logStatusError", "evaluating the outputs failed");
        return 1;
    }
    c->y_valid = 1;
    return 0;
}

static void invalidate(Instance *c) { c->dx_valid = c->y_valid = 0; }

static const char *name_of(fmi2ValueReference vr) {
    if (vr < VR_X) return ptctrl_p_names[vr - VR_P];
    if (vr < VR_DX) return ptctrl_x_names[vr - VR_X];
    if (vr < VR_U) return ptctrl_x_names[vr - VR_DX];
    if (vr < VR_Y) return ptctrl_u_names[vr - VR_U];
    if (vr < VR_END) return ptctrl_y_names[vr - VR_Y];
    return "?";
}

/* -- common functions --------------------------------------------------------------------- */
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    Instance *c = (Instance *)comp;
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    c->logging = loggingOn;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    casadi_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0, a, r, iw, w;
    const char *name = instanceName ? instanceName : PTCTRL_MODEL_IDENTIFIER;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (fmuType != fmi2ModelExchange) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "this FMU supports model exchange only");
        return NULL;
    }
    if (fmuGUID && strcmp(fmuGUID, PTCTRL_GUID) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "GUID mismatch: the binary does not belong to this modelDescription.xml");
        return NULL;
    }
    c = (Instance *)allocate(functions, 1, sizeof(Instance));
    if (!c) return NULL;
    memset(c, 0, sizeof(Instance));
    c->cb = *functions;
    c->logging = loggingOn;
    c->name = (char *)allocate(functions, strlen(name) + 1, 1);
    if (c->name) strcpy(c->name, name);
    PTCTRL_ODE_WORK(&a, &r, &iw, &w);
    sz_arg = a > sz_arg ? a : sz_arg; sz_res = r > sz_res ? r : sz_res;
    sz_iw = iw > sz_iw ? iw : sz_iw; sz_w = w > sz_w ? w : sz_w;
    PTCTRL_OUT_WORK(&a, &r, &iw, &w);
    sz_arg = a > sz_arg ? a : sz_arg; sz_res = r > sz_res ? r : sz_res;
    sz_iw = iw > sz_iw ? iw : sz_iw; sz_w = w > sz_w ? w : sz_w;
    PTCTRL_FWD_WORK(&a, &r, &iw, &w);
    sz_arg = a > sz_arg ? a : sz_arg; sz_res = r > sz_res ? r : sz_res;
    sz_iw = iw > sz_iw ? iw : sz_iw; sz_w = w > sz_w ? w : sz_w;
    c->arg = (const casadi_real **)allocate(functions, (size_t)sz_arg, sizeof(casadi_real *));
    c->res = (casadi_real **)allocate(functions, (size_t)sz_res, sizeof(casadi_real *));
    c->iw = (casadi_int *)allocate(functions, (size_t)sz_iw, sizeof(casadi_int));
    c->w = (casadi_real *)allocate(functions, (size_t)sz_w, sizeof(casadi_real));
    if (!c->name || !c->arg || !c->res || !c->iw || !c->w) {
        release(functions, c->name);
        release(functions, (void *)c->arg);
        release(functions, c->res);
        release(functions, c->iw);
        release(functions, c->w);
        release(functions, c);
        return NULL;
    }
    set_starts(c);
    c->phase = PHASE_INSTANTIATED;
    say(c, fmi2OK, "logAll", "fmi2Instantiate: %s", PTCTRL_MODEL_IDENTIFIER);
    return (fmi2Component)c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    fmi2CallbackFunctions cb;
    if (!c) return;
    cb = c->cb;
    release(&cb, c->name);
    release(&cb, (void *)c->arg);
    release(&cb, c->res);
    release(&cb, c->iw);
    release(&cb, c->w);
    release(&cb, c);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = (Instance *)comp;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!check_phase(c, "fmi2SetupExperiment", P_INST)) return fmi2Error;
    c->time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2EnterInitializationMode", P_INST)) return fmi2Error;
    c->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    int i;
    if (!check_phase(c, "fmi2ExitInitializationMode", P_INIT)) return fmi2Error;
    for (i = 0; i < NP; ++i) {
        if (!isfinite(c->p[i])) return FAIL(c, "parameter %s is not finite", ptctrl_p_names[i]);
    }
    invalidate(c);
    if (eval_dx(c)) return fmi2Error;
    c->phase = PHASE_EVENT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2Terminate", P_RUNNING)) return fmi2Error;
    c->phase = PHASE_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2Reset", P_ANY)) return fmi2Error;
    set_starts(c);
    c->phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[],
                                   size_t nvr, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (!check_phase(c, "fmi2GetReal", P_ANY)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return FAIL(c, "fmi2GetReal: null argument");
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        if (r < VR_X) value[i] = c->p[r - VR_P];
        else if (r < VR_DX) value[i] = c->x[r - VR_X];
        else if (r < VR_U) {
            if (eval_dx(c)) return fmi2Error;
            value[i] = c->dx[r - VR_DX];
        } else if (r < VR_Y) value[i] = c->u[r - VR_U];
        else if (r < VR_END) {
            if (eval_y(c)) return fmi2Error;
            value[i] = c->y[r - VR_Y];
        } else return FAIL(c, "fmi2GetReal: unknown value reference %u", (unsigned)r);
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[],
                                   size_t nvr, const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (!check_phase(c, "fmi2SetReal", P_INST | P_RUNNING)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return FAIL(c, "fmi2SetReal: null argument");
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        int early = c->phase == PHASE_INSTANTIATED || c->phase == PHASE_INITIALIZATION;
        if (r < VR_X) {
            if (!early)
                return FAIL(c, "parameter %s is fixed: set it before fmi2ExitInitializationMode",
                            name_of(r));
            c->p[r - VR_P] = value[i];
        } else if (r < VR_DX) {
            if (!early)
                return FAIL(c, "state %s: use fmi2SetContinuousStates after initialization",
                            name_of(r));
            c->x[r - VR_X] = value[i];
        } else if (r < VR_U) {
            return FAIL(c, "der(%s) is calculated and cannot be set", name_of(r));
        } else if (r < VR_Y) {
            c->u[r - VR_U] = value[i];
        } else if (r < VR_END) {
            return FAIL(c, "output %s is calculated and cannot be set", name_of(r));
        } else {
            return FAIL(c, "fmi2SetReal: unknown value reference %u", (unsigned)r);
        }
    }
    invalidate(c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Integer variables");
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Boolean variables");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no String variables");
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Integer variables");
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Boolean variables");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no String variables");
}

/* -- FMU state ---------------------------------------------------------------------------- */
static void snapshot(const Instance *c, Snapshot *s) {
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->phase = (int)c->phase;
    s->time = c->time;
    memcpy(s->x, c->x, sizeof s->x);
    memcpy(s->u, c->u, sizeof s->u);
    memcpy(s->p, c->p, sizeof s->p);
}

static void restore(Instance *c, const Snapshot *s) {
    c->phase = (Phase)s->phase;
    c->time = s->time;
    memcpy(c->x, s->x, sizeof c->x);
    memcpy(c->u, s->u, sizeof c->u);
    memcpy(c->p, s->p, sizeof c->p);
    invalidate(c);
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    Instance *c = (Instance *)comp;
    Snapshot *s;
    if (!check_phase(c, "fmi2GetFMUstate", P_ANY)) return fmi2Error;
    if (!FMUstate) return FAIL(c, "fmi2GetFMUstate: null argument");
    s = (Snapshot *)*FMUstate;
    if (!s) {
        s = (Snapshot *)allocate(&c->cb, 1, sizeof(Snapshot));
        if (!s) return FAIL(c, "fmi2GetFMUstate: out of memory");
    }
    snapshot(c, s);
    *FMUstate = (fmi2FMUstate)s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    Instance *c = (Instance *)comp;
    const Snapshot *s = (const Snapshot *)FMUstate;
    if (!check_phase(c, "fmi2SetFMUstate", P_ANY)) return fmi2Error;
    if (!s || s->magic != STATE_MAGIC) return FAIL(c, "fmi2SetFMUstate: not a state of this FMU");
    restore(c, s);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    Instance *c = (Instance *)comp;
    if (!c) return fmi2Error;
    if (FMUstate && *FMUstate) {
        release(&c->cb, *FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate,
                                                  size_t *size) {
    (void)FMUstate;
    if (!comp || !size) return fmi2Error;
    *size = sizeof(Snapshot);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    Instance *c = (Instance *)comp;
    if (!c) return fmi2Error;
    if (!FMUstate || !serializedState || size < sizeof(Snapshot))
        return FAIL(c, "fmi2SerializeFMUstate: bad arguments");
    memcpy(serializedState, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp,
                                               const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    Instance *c = (Instance *)comp;
    Snapshot s;
    if (!c) return fmi2Error;
    if (!serializedState || !FMUstate || size != sizeof(Snapshot))
        return FAIL(c, "fmi2DeSerializeFMUstate: wrong size (not a state of this FMU)");
    memcpy(&s, serializedState, sizeof s);
    if (s.magic != STATE_MAGIC) return FAIL(c, "fmi2DeSerializeFMUstate: not a state of this FMU");
    if (!*FMUstate) {
        *FMUstate = (fmi2FMUstate)allocate(&c->cb, 1, sizeof(Snapshot));
        if (!*FMUstate) return FAIL(c, "fmi2DeSerializeFMUstate: out of memory");
    }
    memcpy(*FMUstate, &s, sizeof s);
    return fmi2OK;
}

/* -- directional derivatives (w.r.t. states and inputs) ------------------------------------ */
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (!check_phase(c, "fmi2GetDirectionalDerivative", P_RUNNING)) return fmi2Error;
    memset(c->seed_x, 0, sizeof c->seed_x);
    memset(c->seed_u, 0, sizeof c->seed_u);
    for (i = 0; i < nKnown; ++i) {
        fmi2ValueReference r = vKnown_ref[i];
        if (r >= VR_X && r < VR_DX) c->seed_x[r - VR_X] += dvKnown[i];
        else if (r >= VR_U && r < VR_Y) c->seed_u[r - VR_U] += dvKnown[i];
        else return FAIL(c, "directional derivatives are w.r.t. states and inputs, not %s",
                         name_of(r));
    }
    c->arg[0] = c->x;
    c->arg[1] = c->u;
    c->arg[2] = c->p;
    c->arg[3] = c->seed_x;
    c->arg[4] = c->seed_u;
    c->res[0] = c->sens_dx;
    c->res[1] = c->sens_y;
    if (PTCTRL_FWD(c->arg, c->res, c->iw, c->w, 0))
        return FAIL(c, "evaluating the directional derivative failed");
    for (i = 0; i < nUnknown; ++i) {
        fmi2ValueReference r = vUnknown_ref[i];
        if (r < VR_X) dvUnknown[i] = 0.0;
        else if (r < VR_DX) dvUnknown[i] = c->seed_x[r - VR_X];
        else if (r < VR_U) dvUnknown[i] = c->sens_dx[r - VR_DX];
        else if (r < VR_Y) dvUnknown[i] = c->seed_u[r - VR_U];
        else if (r < VR_END) dvUnknown[i] = c->sens_y[r - VR_Y];
        else return FAIL(c, "fmi2GetDirectionalDerivative: unknown value reference %u",
                         (unsigned)r);
    }
    return fmi2OK;
}

/* -- model exchange --------------------------------------------------------------------- */
FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2EnterEventMode", P_EVENT | P_CONT)) return fmi2Error;
    c->phase = PHASE_EVENT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2NewDiscreteStates", P_EVENT)) return fmi2Error;
    if (!info) return FAIL(c, "fmi2NewDiscreteStates: null argument");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2EnterContinuousTimeMode", P_EVENT)) return fmi2Error;
    c->phase = PHASE_CONTINUOUS;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp,
                                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode,
                                                   fmi2Boolean *terminateSimulation) {
    Instance *c = (Instance *)comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!check_phase(c, "fmi2CompletedIntegratorStep", P_CONT)) return fmi2Error;
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2SetTime", P_INST | P_RUNNING)) return fmi2Error;
    c->time = time; /* the exported ODE does not depend on time explicitly */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[],
                                               size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2SetContinuousStates", P_EVENT | P_CONT)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2SetContinuousStates: nx = %u, expected %d",
                                      (unsigned)nx, NX);
    if (nx) memcpy(c->x, x, nx * sizeof(double));
    invalidate(c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[],
                                          size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2GetDerivatives", P_RUNNING | P_TERM)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2GetDerivatives: nx = %u, expected %d",
                                      (unsigned)nx, NX);
    if (eval_dx(c)) return fmi2Error;
    if (nx) memcpy(derivatives, c->dx, nx * sizeof(double));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[],
                                              size_t ni) {
    Instance *c = (Instance *)comp;
    (void)eventIndicators;
    if (!check_phase(c, "fmi2GetEventIndicators", P_RUNNING | P_TERM)) return fmi2Error;
    if (ni != 0) return FAIL(c, "fmi2GetEventIndicators: this FMU has no event indicators");
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2GetContinuousStates", P_RUNNING | P_TERM)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2GetContinuousStates: nx = %u, expected %d",
                                      (unsigned)nx, NX);
    if (nx) memcpy(x, c->x, nx * sizeof(double));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp,
                                                         fmi2Real x_nominal[], size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2GetNominalsOfContinuousStates", P_ANY)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2GetNominalsOfContinuousStates: nx = %u, "
                                      "expected %d", (unsigned)nx, NX);
    if (nx) memcpy(x_nominal, ptctrl_x_nominal, nx * sizeof(double));
    return fmi2OK;
}
"""
