"""Parameter files: reading and validating TOML, ``--set`` overrides, packaged files.

Messages read ``"<file>: [<table>] <key>: <reason>"``; see :mod:`ptctrl.plant.parameters`
for the file format.
"""

from __future__ import annotations

import importlib.resources
import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ptctrl.errors import ParameterError
from ptctrl.plant.component import Component, Parameter
from ptctrl.plant.component_classes import (
    _check_declared,
    _declaration,
    _known_units,
    _si_unit_of,
    component_class,
)
from ptctrl.plant.parameter_set import COMPONENT_KEY, ParameterSet, _check_path, _finite_float
from ptctrl.units import UNIT_FACTORS, convert_to_si


# -- files ------------------------------------------------------------------------------------
def load_parameters(path: str | os.PathLike[str]) -> ParameterSet:
    """Read a TOML parameter file.

    Parameters
    ----------
    path
        The file. Its name as given appears in every error message and origin.

    Returns
    -------
    ParameterSet
        Values converted to each parameter's SI unit; origins ``"<file> [<table>]"``.

    Raises
    ------
    ParameterError
        Missing or unreadable file, malformed TOML (with line and column), a value that
        is not a number or ``{value, unit}`` table, a non-finite value, an unknown unit;
        and for tables naming their ``component`` class: an unknown class, an unknown
        parameter, a unit that does not convert to the declared one, a value out of
        bounds. Messages read ``"<file>: [<table>] <key>: <reason>"``.
    """
    label = os.fspath(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ParameterError(f"{label}: parameter file not found") from None
    except OSError as exc:
        raise ParameterError(
            f"{label}: cannot read parameter file ({exc.strerror or exc})"
        ) from None
    try:
        document = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"{label}: not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{label}: malformed TOML: {exc}") from None
    return _parse_document(document, label)


def validate_parameter_file(path: str | os.PathLike[str]) -> ParameterSet:
    """Load and fully validate a parameter file (the CLI's ``params validate``).

    Same checks as :func:`load_parameters`, which already validates everything that can
    be checked without a plant.

    Returns
    -------
    ParameterSet
        The validated set.

    Raises
    ------
    ParameterError
        See :func:`load_parameters`.
    """
    return load_parameters(path)


def _parse_document(document: Mapping[str, Any], label: str) -> ParameterSet:
    values: dict[str, float] = {}
    origin: dict[str, str] = {}
    units: dict[str, str] = {}
    components: dict[str, str] = {}
    metadata: dict[str, str] = {}
    for instance, table in document.items():
        if not isinstance(table, dict):
            if isinstance(table, str):
                metadata[instance] = table
                continue
            raise ParameterError(
                f"{label}: top-level key '{instance}' = {table!r}: top-level keys are "
                'metadata strings (title = "..."); parameters belong in a '
                "[<component>] table"
            )
        where = f"{label}: [{instance}]"
        if not instance.isidentifier():
            raise ParameterError(
                f"{where}: '{instance}' is not a valid component instance name (an identifier)"
            )
        cls = _table_class(table, where)
        if cls is not None:
            components[instance] = table[COMPONENT_KEY]
        for key, item in table.items():
            if key == COMPONENT_KEY:
                continue
            at = f"{where} {key}"
            if not key.isidentifier():
                raise ParameterError(f"{at}: '{key}' is not a valid parameter name")
            decl = _declaration(cls, key, at) if cls is not None else None
            value, unit = _parse_value(item, decl, at)
            if decl is not None:
                _check_declared(decl, value, at)
            path = f"{instance}.{key}"
            values[path] = value
            origin[path] = f"{label} [{instance}]"
            if unit is not None:
                units[path] = unit
    return ParameterSet(
        values, origin=origin, components=components, units=units, metadata=metadata
    )


def _table_class(table: Mapping[str, Any], where: str) -> type[Component] | None:
    if COMPONENT_KEY not in table:
        return None
    name = table[COMPONENT_KEY]
    if not isinstance(name, str):
        raise ParameterError(
            f"{where} {COMPONENT_KEY}: expected a component class name string, got {name!r}"
        )
    try:
        return component_class(name)
    except ParameterError as exc:
        raise ParameterError(f"{where} {COMPONENT_KEY}: {exc}") from None


def _parse_value(item: object, decl: Parameter | None, at: str) -> tuple[float, str | None]:
    """``(SI value, SI unit or None)`` of a plain number or ``{value, unit}`` table."""
    if isinstance(item, dict):
        extra = sorted(set(item) - {"value", "unit"})
        if extra or "value" not in item or "unit" not in item:
            raise ParameterError(
                f'{at}: expected {{ value = <number>, unit = "<unit>" }}, got keys '
                f"{sorted(item)}" + (f" (unexpected: {', '.join(extra)})" if extra else "")
            )
        unit = item["unit"]
        if not isinstance(unit, str):
            raise ParameterError(f"{at}: unit {unit!r} is not a string")
        number = _finite_float(item["value"], at)
        if decl is not None:
            try:
                si = convert_to_si(number, unit, decl.unit)
            except ValueError as exc:
                raise ParameterError(f"{at}: {exc}") from None
            return _finite_float(si, at), decl.unit
        if unit not in _known_units():
            convertible = ", ".join(sorted(UNIT_FACTORS))
            raise ParameterError(
                f"{at}: unknown unit '{unit}' (convertible units: {convertible}; or write "
                "the parameter's SI unit)"
            )
        si_unit = _si_unit_of(unit)
        return _finite_float(convert_to_si(number, unit, si_unit), at), si_unit
    if isinstance(item, bool) or not isinstance(item, int | float):
        raise ParameterError(
            f'{at}: {item!r} is not a number or a {{ value = <number>, unit = "<unit>" }} table'
        )
    return _finite_float(item, at), decl.unit if decl is not None else None


# -- CLI helpers and packaged files --------------------------------------------------------------
def parse_set_option(text: str) -> tuple[str, float]:
    """Parse a ``--set KEY=VALUE`` override (``"J1.J=0.2"``, value in the SI unit).

    Returns
    -------
    tuple[str, float]
        The parameter path and the value.

    Raises
    ------
    ParameterError
        If ``text`` is not ``<component>.<parameter>=<finite number>``; the message
        quotes ``text``.
    """
    where = f"--set {text!r}"
    key, sep, raw = text.partition("=")
    if not sep:
        raise ParameterError(f"{where}: expected KEY=VALUE, e.g. J1.J=0.2")
    key, raw = key.strip(), raw.strip()
    _check_path(key, where)
    try:
        value = float(raw)
    except ValueError:
        raise ParameterError(f"{where}: value '{raw}' is not a number") from None
    if not math.isfinite(value):
        raise ParameterError(f"{where}: value '{raw}' is not finite")
    return key, value


def _packaged_directory() -> Path:
    return Path(str(importlib.resources.files("ptctrl").joinpath("data", "params")))


def packaged_parameter_files() -> list[str]:
    """Names (without ``.toml``) of the parameter files shipped with ptctrl."""
    directory = _packaged_directory()
    return sorted(p.stem for p in directory.glob("*.toml")) if directory.is_dir() else []


def packaged_parameter_file(name: str) -> Path:
    """Path of a parameter file shipped in ``ptctrl/data/params``.

    Parameters
    ----------
    name
        File name with or without ``.toml`` (``"two_inertia_demo"``).

    Returns
    -------
    pathlib.Path
        The file, for :func:`load_parameters`.

    Raises
    ------
    ParameterError
        If no such file is shipped; the message lists the available names.
    """
    stem = name.removesuffix(".toml")
    path = _packaged_directory() / f"{stem}.toml"
    if "/" in stem or "\\" in stem or not path.is_file():
        available = ", ".join(packaged_parameter_files()) or "none"
        raise ParameterError(f"no packaged parameter file '{name}'; available: {available}")
    return path
