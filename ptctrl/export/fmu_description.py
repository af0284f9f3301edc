"""``modelDescription.xml`` of an exported mode: variables by ptctrl path with units,
value references and the structural dependencies of outputs and derivatives."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    import numpy as np

    from ptctrl.export.fmu_model import FmuModel
    from ptctrl.plant.plant import Plant

_STRUCTURED_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def model_description(
    plant: Plant,
    model: FmuModel,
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
        units[n] = plant.unit_of(n)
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
