"""Validation of the entries of a sweep document: keys, numbers, grid and Monte Carlo
variables, ``[fixed]`` values and the ``params`` file; every problem is a
:class:`~ptctrl.sweep.spec_types.SweepSpecError` naming the file and the key."""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ptctrl.sweep.spec_types import SweepSpecError, SweepVariable
from ptctrl.units import convert_to_si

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
