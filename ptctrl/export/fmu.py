"""FMI 2.0 model-exchange FMUs of an assembled plant in one mode combination.

:func:`export_fmu` turns the ODE ``ẋ = f(x, u, p)`` of one mode combination of a
:class:`~ptctrl.plant.plant.Plant` (and its named signals as outputs) into a
self-contained FMU that any FMI 2.0 importer (FMPy, Simulink, Dymola, OpenModelica, ...)
integrates with its own solver:

1. CasADi's code generator writes C for the right-hand side, the outputs and their
   forward directional derivatives (``<id>_model.c``);
2. a hand-written FMI 2.0 wrapper (:data:`~ptctrl.export.fmu_sources.WRAPPER_C`,
   ``<id>_fmi2.c``) implements the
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

The steps live in their own modules (:mod:`~ptctrl.export.fmu_model`,
:mod:`~ptctrl.export.fmu_sources` with the wrapper in ``templates/fmi2_wrapper.c``,
:mod:`~ptctrl.export.fmu_description`, :mod:`~ptctrl.export.fmu_build`); this module
runs them in order.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ptctrl.export.fmu_build import (
    compile_binary,
    find_compiler,
    fmi2_include_dir,
    host_platform,
    zip_fmu,
)
from ptctrl.export.fmu_description import model_description
from ptctrl.export.fmu_model import model_functions
from ptctrl.export.fmu_sources import CONFIG_HEADER, WRAPPER_C, config_header
from ptctrl.export.fmu_types import FmuExport, FmuExportError

if TYPE_CHECKING:
    from ptctrl.plant.dae import ModeDae
    from ptctrl.plant.plant import Plant

__all__ = ["export_fmu"]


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

    folder, suffix, link_flags = host_platform()
    include = fmi2_include_dir()
    cc = find_compiler(compiler)
    model = model_functions(identifier, dae, outputs)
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
        draft, _ = model_description(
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
        xml, vr = model_description(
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
        (build / CONFIG_HEADER).write_text(config_header(model, guid, x_mode, u0, p0, nominal))
        binary = build / f"{identifier}{suffix}"
        compile_binary(cc, include, build, sources, binary, link_flags)
        zip_fmu(
            path,
            xml,
            binary,
            folder,
            build,
            (*sources, f"{identifier}_model.h", CONFIG_HEADER),
        )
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
