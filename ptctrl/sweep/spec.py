"""Sweep specifications: a grid or a Monte Carlo sample of cases, read from TOML.

A sweep runs one *task* (a named evaluator, see :data:`ptctrl.sweep.tasks.TASKS`) for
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

import difflib
import math
import numbers
import os
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ptctrl.sweep.spec_types import (
    KINDS,
    MAX_CASES,
    TABLE_SUFFIXES,
    SweepSpec,
    SweepSpecError,
    SweepVariable,
)
from ptctrl.sweep.tasks import TASK_ALIASES, TASKS, make_task
from ptctrl.units import convert_to_si

__all__ = [
    "load_sweep_spec",
    "packaged_sweep_spec",
    "packaged_sweep_specs",
    "parse_sweep_spec",
]

_GRID_KEYS = ("values", "start", "stop", "num", "unit")
_DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std")}
_MC_KEYS = ("distribution", "unit", "low", "high", "mean", "std")
_ENTRY_KEYS = frozenset(_GRID_KEYS) | frozenset(_MC_KEYS) | {"value"}


# -- helpers ----------------------------------------------------------------------------------
def _hint(name: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def _check_keys(table: Mapping[str, Any], allowed: Sequence[str], source: str, where: str) -> None:
    for key in table:
        if key not in allowed:
            prefix = f"{where} " if where else ""
            raise SweepSpecError(
                f"{source}: {prefix}unknown key '{key}'{_hint(key, allowed)}; "
                f"allowed: {', '.join(allowed)}"
            )


def _string(document: Mapping[str, Any], key: str, source: str, *, default: str) -> str:
    value = document.get(key, default)
    if not isinstance(value, str):
        raise SweepSpecError(f"{source}: {key}: must be a string, not {value!r}")
    return value


def _number(value: object, source: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SweepSpecError(f"{source}: {where}: {value!r} is not a number")
    out = float(value)
    if not math.isfinite(out):
        raise SweepSpecError(f"{source}: {where}: {value!r} is not finite")
    return out


def _positive_int(
    document: Mapping[str, Any], key: str, source: str, *, required: bool
) -> int | None:
    if key not in document:
        if required:
            raise SweepSpecError(f"{source}: missing key '{key}' (a positive integer)")
        return None
    value = document[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepSpecError(f"{source}: {key}: must be a positive integer, not {value!r}")
    return int(value)


def _seed(document: Mapping[str, Any], source: str) -> int:
    if "seed" not in document:
        raise SweepSpecError(
            f"{source}: missing key 'seed': a monte_carlo sweep needs an integer seed so that "
            "it is reproducible"
        )
    value = document["seed"]
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise SweepSpecError(f"{source}: seed: must be an integer >= 0, not {value!r}")
    return int(value)


def _is_entry(value: object) -> bool:
    """A variable's entry (not a nested table of dotted names)."""
    if not isinstance(value, Mapping):
        return True
    return bool(set(value) & _ENTRY_KEYS) or not value


def _entries(table: Mapping[str, Any], section: str, source: str) -> list[tuple[str, Any]]:
    """``(name, entry)`` pairs of a section, nested dotted tables flattened, in order."""
    out: list[tuple[str, Any]] = []

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for key, value in node.items():
            name = f"{prefix}{key}"
            if _is_entry(value):
                if any(n == name for n, _ in out):
                    raise SweepSpecError(f"{source}: [{section}] {name}: given twice")
                out.append((name, value))
            else:
                walk(value, f"{name}.")

    walk(table, "")
    return out


def _declared_unit(
    name: str, declared: Mapping[str, Any], task: str, source: str, section: str
) -> str | None:
    if name not in declared:
        raise SweepSpecError(
            f"{source}: [{section}] {name}: not a variable of task '{task}'"
            f"{_hint(name, list(declared))} (plant parameters by path and the task's own "
            "variables; see 'ptctrl sweep --help')"
        )
    return declared[name].unit


def _unit_of(
    entry: Mapping[str, Any], name: str, si_unit: str | None, source: str, where: str
) -> str | None:
    unit = entry.get("unit")
    if unit is None:
        return None
    if not isinstance(unit, str):
        raise SweepSpecError(f"{source}: [{where}] {name}: unit must be a string, not {unit!r}")
    if si_unit is None:
        raise SweepSpecError(
            f"{source}: [{where}] {name}: this variable has no declared unit; drop 'unit' "
            "and give the value as the variable expects"
        )
    try:
        convert_to_si(1.0, unit, si_unit)
    except ValueError as exc:
        raise SweepSpecError(f"{source}: [{where}] {name}: {exc}") from None
    return unit


def _fixed_value(entry: object, name: str, si_unit: str | None, source: str) -> float:
    where = f"[fixed] {name}"
    if isinstance(entry, Mapping):
        _check_keys(entry, ("value", "unit"), source, where)
        if "value" not in entry:
            raise SweepSpecError(f"{source}: {where}: missing 'value'")
        unit = _unit_of(entry, name, si_unit, source, "fixed")
        value = _number(entry["value"], source, where)
        return SweepVariable(name, unit, si_unit=si_unit).to_si(value)
    return _number(entry, source, where)


def _grid_variable(entry: object, name: str, si_unit: str | None, source: str) -> SweepVariable:
    where = f"[parameters] {name}"
    if isinstance(entry, list):
        entry = {"values": entry}
    if not isinstance(entry, Mapping):
        raise SweepSpecError(
            f"{source}: {where}: give {{ values = [...] }} or {{ start, stop, num }}, not {entry!r}"
        )
    if "distribution" in entry:
        raise SweepSpecError(
            f"{source}: {where}: a distribution belongs in a monte_carlo sweep (kind = "
            '"monte_carlo"); a grid takes values or start/stop/num'
        )
    _check_keys(entry, _GRID_KEYS, source, where)
    unit = _unit_of(entry, name, si_unit, source, "parameters")
    if "values" in entry:
        extra = [k for k in ("start", "stop", "num") if k in entry]
        if extra:
            raise SweepSpecError(
                f"{source}: {where}: give either 'values' or start/stop/num, not both"
            )
        raw = entry["values"]
        if not isinstance(raw, list) or not raw:
            raise SweepSpecError(f"{source}: {where}: values must be a non-empty list")
        values = tuple(_number(v, source, f"{where} values[{i}]") for i, v in enumerate(raw))
    else:
        missing = [k for k in ("start", "stop", "num") if k not in entry]
        if missing:
            raise SweepSpecError(
                f"{source}: {where}: missing {', '.join(missing)} (or give 'values')"
            )
        start = _number(entry["start"], source, f"{where} start")
        stop = _number(entry["stop"], source, f"{where} stop")
        num = entry["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise SweepSpecError(f"{source}: {where}: num must be a positive integer, not {num!r}")
        values = tuple(float(v) for v in np.linspace(start, stop, num))
    variable = SweepVariable(name, unit, values=values, si_unit=si_unit)
    for v in values:
        _check_conversion(variable, v, source, where)
    return variable


def _mc_variable(entry: object, name: str, si_unit: str | None, source: str) -> SweepVariable:
    where = f"[parameters] {name}"
    if not isinstance(entry, Mapping) or "distribution" not in entry:
        raise SweepSpecError(
            f"{source}: {where}: a monte_carlo sweep needs a distribution, e.g. "
            '{ distribution = "uniform", low = ..., high = ... } or '
            '{ distribution = "normal", mean = ..., std = ... }'
        )
    kind = entry["distribution"]
    if kind not in _DISTRIBUTIONS:
        raise SweepSpecError(
            f"{source}: {where}: unknown distribution {kind!r}"
            f"{_hint(str(kind), list(_DISTRIBUTIONS))}; use one of {', '.join(_DISTRIBUTIONS)}"
        )
    keys = _DISTRIBUTIONS[kind]
    _check_keys(entry, ("distribution", "unit", *keys), source, where)
    missing = [k for k in keys if k not in entry]
    if missing:
        raise SweepSpecError(
            f"{source}: {where}: a {kind} distribution needs {', '.join(keys)}; "
            f"missing {', '.join(missing)}"
        )
    a = _number(entry[keys[0]], source, f"{where} {keys[0]}")
    b = _number(entry[keys[1]], source, f"{where} {keys[1]}")
    if kind == "uniform" and not a < b:
        raise SweepSpecError(f"{source}: {where}: low ({a!r}) must be below high ({b!r})")
    if kind == "normal" and b < 0.0:
        raise SweepSpecError(f"{source}: {where}: std must be >= 0, not {b!r}")
    unit = _unit_of(entry, name, si_unit, source, "parameters")
    variable = SweepVariable(name, unit, distribution=kind, a=a, b=b, si_unit=si_unit)
    _check_conversion(variable, a, source, where)
    return variable


def _check_conversion(variable: SweepVariable, value: float, source: str, where: str) -> None:
    try:
        variable.to_si(value)
    except ValueError as exc:
        raise SweepSpecError(f"{source}: {where}: {exc}") from None


def _parameter_file(
    raw: object, base: Path, declared: Mapping[str, Any], task: str, source: str
) -> dict[str, float]:
    from ptctrl.plant.parameters import load_parameters

    if not isinstance(raw, str) or not raw.strip():
        raise SweepSpecError(f"{source}: params: must be a parameter file name, not {raw!r}")
    file = Path(raw) if Path(raw).is_absolute() else base / raw
    if not file.is_file():
        raise SweepSpecError(f"{source}: params: parameter file '{file}' not found")
    values = load_parameters(file)
    for name in values:
        if name not in declared:
            raise SweepSpecError(
                f"{source}: params: {file.name}: '{name}' is not a parameter of the plant of "
                f"task '{task}'{_hint(name, list(declared))}"
            )
    return {name: float(values[name]) for name in values}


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
