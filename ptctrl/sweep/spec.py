"""Sweep specifications: a grid or a Monte Carlo sample of cases, read from TOML.

A sweep runs one *task* (a named evaluator, see :data:`ptctrl.sweep.runner.TASKS`) for
every *case*: a set of values of the task's variables (plant parameters by path,
operating-point values, controller weights). The file says which variables vary and
how::

    title = "Blade angles of the Table 3.1 converter"
    kind = "grid"                       # or "monte_carlo"
    task = "converter-characteristic"   # or "operating-point" (alias "trim"), "cycle"
    output = "blade_angles.csv"         # optional; relative to the working directory
    params = "my_converter.toml"        # optional parameter file (relative to this file)

    [options]                           # options of the task
    w_p = 200.0

    [fixed]                             # values held in every case
    "converter.A" = 0.0097

    [parameters]                        # the swept variables
    "converter.alpha_t" = { values = [-65.0, -59.0, -53.0], unit = "deg" }
    "converter.alpha_s" = { start = 55.0, stop = 75.0, num = 5, unit = "deg" }

A Monte Carlo sweep draws ``samples`` cases with a NumPy ``PCG64`` generator seeded by
``seed`` (required, so a sweep is reproducible)::

    kind = "monte_carlo"
    samples = 64
    seed = 20240613
    [parameters]
    "converter.A" = { distribution = "normal", mean = 0.0097, std = 0.0002 }
    "converter.r_p" = { distribution = "uniform", low = 0.108, high = 0.112 }

Variable paths contain dots, so they are quoted TOML keys; unquoted dotted keys
(``converter.A = ...``, read by TOML as nested tables) are accepted too. Values are in
the variable's SI unit unless a ``unit`` is given (converted by
:func:`ptctrl.units.convert_to_si`). Grid cases are the Cartesian product of the
variables in file order, the last one varying fastest; Monte Carlo samples are drawn
variable by variable in file order. Every problem is a :class:`SweepSpecError` naming
the file and the key.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from ptctrl.sweep.spec_entries import (
    _check_keys,
    _declared_unit,
    _entries,
    _fixed_value,
    _grid_variable,
    _hint,
    _mc_variable,
    _parameter_file,
    _positive_int,
    _seed,
    _string,
)
from ptctrl.sweep.spec_types import (
    KINDS,
    MAX_CASES,
    SweepSpec,
    SweepSpecError,
    SweepVariable,
)
from ptctrl.sweep.spec_types import TABLE_SUFFIXES as TABLE_SUFFIXES
from ptctrl.sweep.tasks import TASK_ALIASES, TASKS, make_task

__all__ = [
    "KINDS",
    "MAX_CASES",
    "SweepSpec",
    "SweepSpecError",
    "SweepVariable",
    "load_sweep_spec",
    "packaged_sweep_spec",
    "packaged_sweep_specs",
    "parse_sweep_spec",
]

_TOP_KEYS = (
    "title",
    "description",
    "kind",
    "task",
    "output",
    "params",
    "samples",
    "seed",
    "options",
    "fixed",
    "parameters",
)


# -- loading ----------------------------------------------------------------------------------
def load_sweep_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep specification file.

    Parameters
    ----------
    path
        TOML file.

    Returns
    -------
    SweepSpec

    Raises
    ------
    SweepSpecError
        Malformed TOML, unknown keys, unknown task or variables, bad values or
        distributions; the message names the file and the key.
    OSError
        The file cannot be read.
    """
    path = Path(path)
    with path.open("rb") as fh:
        try:
            document = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise SweepSpecError(f"{path}: invalid TOML: {exc}") from None
    return parse_sweep_spec(document, source=str(path), base_dir=path.parent, path=path)


def parse_sweep_spec(
    document: Mapping[str, Any],
    *,
    source: str = "<sweep spec>",
    base_dir: str | os.PathLike[str] | None = None,
    path: Path | None = None,
) -> SweepSpec:
    """Validate a parsed sweep specification.

    Parameters
    ----------
    document
        The TOML document as a mapping.
    source
        Label for messages (a file name).
    base_dir
        Folder that relative ``params`` files and task file options are resolved
        against (default: the working directory).
    path
        The spec file, if any (kept on the result).

    Returns
    -------
    SweepSpec

    Raises
    ------
    SweepSpecError
        See :func:`load_sweep_spec`.
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    _check_keys(document, _TOP_KEYS, source, "")
    title = _string(document, "title", source, default=path.stem if path else "sweep")
    description = _string(document, "description", source, default="")

    kind = document.get("kind")
    if kind is None:
        raise SweepSpecError(f"{source}: missing key 'kind' (one of {', '.join(KINDS)})")
    if kind not in KINDS:
        raise SweepSpecError(
            f"{source}: kind: {kind!r} is not a sweep kind; use one of {', '.join(KINDS)}"
        )

    task_name = document.get("task")
    known_tasks = sorted({*TASKS, *TASK_ALIASES})
    if task_name is None:
        raise SweepSpecError(f"{source}: missing key 'task' (one of {', '.join(known_tasks)})")
    if not isinstance(task_name, str) or TASK_ALIASES.get(task_name, task_name) not in TASKS:
        raise SweepSpecError(
            f"{source}: task: unknown task {task_name!r}{_hint(str(task_name), known_tasks)}; "
            f"known: {', '.join(known_tasks)}"
        )
    task_name = TASK_ALIASES.get(task_name, task_name)

    options = document.get("options", {})
    if not isinstance(options, Mapping):
        raise SweepSpecError(f"{source}: options: must be a table, not {options!r}")
    options = TASKS[task_name].resolve_paths(dict(options), base)
    task = make_task(task_name, options, source=source)
    declared = task.variables()

    fixed: dict[str, float] = {}
    if "params" in document:
        fixed.update(_parameter_file(document["params"], base, declared, task_name, source))
    fixed_table = document.get("fixed", {})
    if not isinstance(fixed_table, Mapping):
        raise SweepSpecError(f"{source}: fixed: must be a table, not {fixed_table!r}")
    fixed_entries = _entries(fixed_table, "fixed", source)
    for name, entry in fixed_entries:
        unit = _declared_unit(name, declared, task_name, source, "fixed")
        fixed[name] = _fixed_value(entry, name, unit, source)

    table = document.get("parameters")
    if table is None:
        raise SweepSpecError(f"{source}: missing table [parameters] (the swept variables)")
    if not isinstance(table, Mapping):
        raise SweepSpecError(f"{source}: parameters: must be a table, not {table!r}")
    variables = []
    for name, entry in _entries(table, "parameters", source):
        unit = _declared_unit(name, declared, task_name, source, "parameters")
        if any(name == n for n, _ in fixed_entries):
            raise SweepSpecError(
                f"{source}: [parameters] {name}: also given in [fixed]; keep one of them"
            )
        if kind == "grid":
            variables.append(_grid_variable(entry, name, unit, source))
        else:
            variables.append(_mc_variable(entry, name, unit, source))
    if not variables:
        raise SweepSpecError(f"{source}: [parameters] is empty: give at least one variable")

    samples = seed = None
    if kind == "monte_carlo":
        samples = _positive_int(document, "samples", source, required=True)
        seed = _seed(document, source)
    else:
        for key in ("samples", "seed"):
            if key in document:
                raise SweepSpecError(
                    f"{source}: {key}: only a monte_carlo sweep has '{key}' (this is a grid)"
                )
    output = None
    if "output" in document:
        raw = document["output"]
        if not isinstance(raw, str) or not raw.strip():
            raise SweepSpecError(f"{source}: output: must be a file name, not {raw!r}")
        output = Path(raw)
        if output.suffix.lower() not in TABLE_SUFFIXES:
            raise SweepSpecError(
                f"{source}: output: unknown table format {output.suffix or '(none)'!r} of "
                f"'{raw}'; use one of {', '.join(TABLE_SUFFIXES)}"
            )
    spec = SweepSpec(
        source=source,
        title=title,
        kind=kind,
        task=task_name,
        options=options,
        fixed=fixed,
        variables=tuple(variables),
        samples=samples,
        seed=seed,
        output=output,
        path=path,
        description=description,
    )
    if spec.n_cases > MAX_CASES:
        raise SweepSpecError(
            f"{source}: the sweep has {spec.n_cases} cases (more than {MAX_CASES}); split it"
        )
    return spec


# -- packaged examples -----------------------------------------------------------------------
def _packaged_directory() -> Path:
    return Path(str(resources.files("ptctrl.data"))) / "sweeps"


def packaged_sweep_specs() -> list[str]:
    """Names of the example sweep specifications shipped with ptctrl."""
    folder = _packaged_directory()
    return sorted(p.stem for p in folder.glob("*.toml")) if folder.is_dir() else []


def packaged_sweep_spec(name: str) -> Path:
    """Path of a packaged example spec by name (``"converter_blade_angles"``).

    Raises
    ------
    SweepSpecError
        No packaged spec has that name (the message lists them).
    """
    candidate = _packaged_directory() / f"{name.removesuffix('.toml')}.toml"
    if not candidate.is_file():
        known = packaged_sweep_specs()
        raise SweepSpecError(
            f"no sweep spec file '{name}' and no packaged example of that name"
            f"{_hint(name, known)}; packaged: {', '.join(known) or 'none'}"
        )
    return candidate
