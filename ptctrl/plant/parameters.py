"""Parameter sets as data: TOML files, overrides, and where every value came from.

A parameter set maps paths ``"<component instance>.<parameter>"`` (``"J1.J"``) to
numbers in the parameter's declared SI unit. Files are TOML, one table per component
instance::

    title = "Two-inertia rig"              # optional top-level metadata (strings)

    [J1]                                   # a component instance name
    component = "Inertia"                  # optional: the component class
    J = 0.05                               # plain number: the declared SI unit
    [shaft]
    component = "SpringDamper"
    c = { value = 500.0, unit = "N*m/rad" }   # value with a unit, converted to SI

When a table names its ``component`` class, every key is checked against the class's
:class:`~ptctrl.plant.component.Parameter` declarations: the name must exist, the unit
must convert to the declared one and the value must lie within the bounds. Without it
only finiteness and the unit's existence can be checked; the remaining checks happen
when the set meets a plant in :meth:`ptctrl.plant.plant.Plant.parameter_vector`.

Every failure is a :class:`~ptctrl.errors.ParameterError` naming the file, the table
and the key, e.g. ``"params.toml: [J1] J: value -1.0 must be > 0 [kg*m^2]"``.

The module holds the component-class lookup (for tables that name their class), the
:class:`ParameterSet` and the reading of files, ``--set`` overrides and packaged files.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.resources
import json
import math
import numbers
import os
import re
import tomllib
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ptctrl.errors import ParameterError
from ptctrl.plant.component import Component, Parameter
from ptctrl.units import UNIT_FACTORS, convert_to_si

__all__ = [
    "ParameterSet",
    "component_class",
    "load_parameters",
    "packaged_parameter_file",
    "packaged_parameter_files",
    "parse_set_option",
    "validate_parameter_file",
]


# -- component classes --------------------------------------------------------------------
#: Packages whose component classes parameter files may name.
COMPONENT_PACKAGES = (
    "ptctrl.plant.library",
    "ptctrl.plant.converter",
    "ptctrl.plant.driveline",
    "ptctrl.plant.engine",
)


def _all_component_classes() -> list[type[Component]]:
    for package in COMPONENT_PACKAGES:
        importlib.import_module(package)

    seen: dict[type[Component], None] = {}
    stack = list(Component.__subclasses__())
    while stack:
        cls = stack.pop()
        if cls not in seen:
            seen[cls] = None
            stack.extend(cls.__subclasses__())
    return list(seen)


def component_class(name: str) -> type[Component]:
    """Find a component class by its name.

    Searches every subclass of :class:`~ptctrl.plant.component.Component` (recursively)
    after importing the packages of :data:`COMPONENT_PACKAGES`, so user classes are found once their
    module is imported.

    Parameters
    ----------
    name
        Class name (``"Inertia"``) or, to tell apart two classes of the same name, the
        qualified name ``"<module>.<class>"`` (``"ptctrl.plant.library.mechanical.Inertia"``).

    Returns
    -------
    type[Component]
        The component class.

    Raises
    ------
    ParameterError
        If no class, or more than one class, has that name; the message lists the known
        names.
    """
    classes = _all_component_classes()
    if "." in name:
        matches = [c for c in classes if f"{c.__module__}.{c.__qualname__}" == name]
    else:
        matches = [c for c in classes if c.__name__ == name]
    if len(matches) == 1:
        return matches[0]
    if matches:
        qualified = sorted(f"{c.__module__}.{c.__qualname__}" for c in matches)
        raise ParameterError(
            f"component class name '{name}' is ambiguous: {', '.join(qualified)} "
            "(use the qualified name)"
        )
    known = sorted({c.__name__ for c in classes})
    close = difflib.get_close_matches(name.rsplit(".", 1)[-1], known, n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise ParameterError(
        f"unknown component class '{name}'{hint}; known: {', '.join(known) or 'none'}"
    )


def _known_units() -> set[str]:
    """Units a file may write without a component class: convertible or declared SI units."""
    units = set(UNIT_FACTORS) | {si for si, _ in UNIT_FACTORS.values()}
    for cls in _all_component_classes():
        units.update(p.unit for p in cls.parameter_declarations().values())
    return units


def _si_unit_of(unit: str) -> str:
    """SI unit a known unit converts to (the unit itself if it is already SI)."""
    return UNIT_FACTORS[unit][0] if unit in UNIT_FACTORS else unit


def _check_declared(decl: Parameter, value: float, where: str) -> None:
    reason = decl.check(value)
    if reason:
        raise ParameterError(f"{where}: {reason}")


def _declaration(cls: type[Component], name: str, where: str) -> Parameter:
    """The declaration of parameter ``name`` of ``cls``; suggests close names if unknown."""
    decls = cls.parameter_declarations()
    if name in decls:
        return decls[name]
    if not decls:
        raise ParameterError(f"{where}: {cls.__name__} has no parameters")
    close = difflib.get_close_matches(name, list(decls), n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise ParameterError(
        f"{where}: '{name}' is not a parameter of {cls.__name__}{hint}; "
        f"its parameters: {', '.join(decls)}"
    )


#: Key of a component table that names the component class instead of a parameter.
COMPONENT_KEY = "component"

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


# -- paths and values ----------------------------------------------------------------------
def _check_path(path: object, where: str) -> str:
    """Return ``path`` if it reads ``<instance>.<parameter>`` (two identifiers)."""
    if not isinstance(path, str):
        raise ParameterError(f"{where}: parameter path {path!r} is not a string")
    parts = path.split(".")
    if len(parts) != 2 or not all(part.isidentifier() for part in parts):
        raise ParameterError(
            f"{where}: '{path}' is not a parameter path '<component>.<parameter>' (e.g. 'J1.J')"
        )
    return path


def _finite_float(value: object, where: str) -> float:
    """``value`` as a finite float, or a :class:`ParameterError` naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{where}: value {value!r} is not a number")
    try:
        number = float(value)
    except OverflowError:
        raise ParameterError(f"{where}: value {value!r} is too large for a float") from None
    if not math.isfinite(number):
        raise ParameterError(f"{where}: value {number!r} is not finite")
    return number


# -- the set --------------------------------------------------------------------------------
class ParameterSet(Mapping[str, float]):
    """Immutable mapping ``path -> value`` [declared SI unit] with the origin of each value.

    Parameters
    ----------
    values
        Values by path ``"<component>.<parameter>"``, in the parameter's SI unit.
    origin
        Where each value came from (``"params.toml [J1]"``, ``"override"``, ``"--set"``);
        paths not named get ``source``.
    components
        Component class name by instance name, for the instances whose class is known.
        Values of those instances are checked against the class's declarations.
    units
        SI unit by path, for values whose unit is known.
    metadata
        Top-level strings of the file (``title``, ...).
    source
        Origin of values not named in ``origin``.

    Raises
    ------
    ParameterError
        A path that is not ``<component>.<parameter>``, a non-finite value or, for an
        instance of known class, an unknown name or a value out of bounds.

    Examples
    --------
    >>> p = ParameterSet({"J1.J": 0.05}, source="example")
    >>> p["J1.J"], p.origin["J1.J"]
    (0.05, 'example')
    >>> p.with_overrides({"J1.J": 0.1}, source="--set").origin["J1.J"]
    '--set'
    """

    __slots__ = ("_components", "_metadata", "_origin", "_units", "_values")

    def __init__(
        self,
        values: Mapping[str, float] | None = None,
        *,
        origin: Mapping[str, str] | None = None,
        components: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        metadata: Mapping[str, str] | None = None,
        source: str = "override",
    ) -> None:
        origin = dict(origin or {})
        checked: dict[str, float] = {}
        where_of: dict[str, str] = {}
        for path, value in (values or {}).items():
            where = origin.get(path, source) if isinstance(path, str) else source
            _check_path(path, where)
            checked[path] = _finite_float(value, f"{where}: {path}")
            where_of[path] = where
        self._values: dict[str, float] = checked
        self._origin: dict[str, str] = where_of
        self._components: dict[str, str] = dict(components or {})
        self._units: dict[str, str] = {k: v for k, v in (units or {}).items() if k in checked}
        self._metadata: dict[str, str] = dict(metadata or {})
        for path, value in checked.items():
            instance, name = path.split(".")
            cls_name = self._components.get(instance)
            if cls_name is None:
                continue
            decl = _declaration(component_class(cls_name), name, f"{where_of[path]}: {path}")
            _check_declared(decl, value, f"{where_of[path]}: {path}")
            self._units[path] = decl.unit

    # -- Mapping protocol
    def __getitem__(self, path: str) -> float:
        try:
            return self._values[path]
        except KeyError:
            close = difflib.get_close_matches(str(path), list(self._values), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise KeyError(f"no parameter '{path}' in this set{hint}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __contains__(self, path: object) -> bool:
        return path in self._values

    def get(self, path: str, default: float | None = None) -> float | None:  # type: ignore[override]
        """The value of ``path``, or ``default`` if the set has none."""
        return self._values.get(path, default)

    def __len__(self) -> int:
        return len(self._values)

    # -- provenance
    @property
    def origin(self) -> dict[str, str]:
        """Where each value came from, by path (a copy)."""
        return dict(self._origin)

    @property
    def components(self) -> Mapping[str, str]:
        """Component class name by instance name, where the file gave one."""
        return MappingProxyType(self._components)

    @property
    def units(self) -> Mapping[str, str]:
        """SI unit of each value whose unit is known (declared, or written in the file)."""
        return MappingProxyType(self._units)

    @property
    def metadata(self) -> Mapping[str, str]:
        """Top-level strings of the file (``title``, ...)."""
        return MappingProxyType(self._metadata)

    @property
    def title(self) -> str | None:
        """The file's ``title``, if any."""
        return self._metadata.get("title")

    # -- derived sets
    def with_overrides(
        self, mapping: Mapping[str, float], source: str = "override"
    ) -> ParameterSet:
        """A new set with ``mapping``'s values replacing or adding to this one's.

        Parameters
        ----------
        mapping
            Values by path [declared SI unit].
        source
            Origin recorded for the overridden values (``"--set"``, a file name).

        Returns
        -------
        ParameterSet
            The new set; ``self`` is unchanged.

        Raises
        ------
        ParameterError
            A bad path or value (checked against the class declaration when known).
        """
        values = {**self._values, **mapping}
        origin = {**self._origin, **dict.fromkeys(mapping, source)}
        return ParameterSet(
            values,
            origin=origin,
            components=self._components,
            units=self._units,
            metadata=self._metadata,
            source=source,
        )

    def merged(self, other: ParameterSet) -> ParameterSet:
        """A new set with ``other``'s values (and their origins) taking precedence.

        Raises
        ------
        ParameterError
            If the two sets give different component classes to the same instance.
        """
        for instance, cls_name in other.components.items():
            mine = self._components.get(instance)
            if mine is not None and mine != cls_name:
                raise ParameterError(
                    f"cannot merge parameter sets: instance '{instance}' is a {mine} in one "
                    f"and a {cls_name} in the other"
                )
        return ParameterSet(
            {**self._values, **other},
            origin={**self._origin, **other.origin},
            components={**self._components, **other.components},
            units={**self._units, **other.units},
            metadata={**other.metadata, **self._metadata},
        )

    def diff(self, other: Mapping[str, float]) -> dict[str, tuple[float | None, float | None]]:
        """Paths whose values differ: ``path -> (value here, value in other)``.

        A path present in only one of the sets has ``None`` on the other side.
        """
        out: dict[str, tuple[float | None, float | None]] = {}
        for path in [*self._values, *(k for k in other if k not in self._values)]:
            mine, theirs = self._values.get(path), other.get(path)
            if mine != theirs:
                out[path] = (mine, None if theirs is None else float(theirs))
        return out

    def to_dict(self) -> dict[str, float]:
        """The values as a plain ``path -> value`` dict [SI]."""
        return dict(self._values)

    def to_toml(self) -> str:
        """The set as TOML text that :func:`load_parameters` reads back to the same values.

        Values are written as plain numbers in SI (``repr`` of the float, so they round
        trip exactly), one table per instance, with ``component`` where it is known.
        """
        lines: list[str] = []
        for key, text in self._metadata.items():
            lines.append(f"{_toml_key(key)} = {_toml_string(text)}")
        by_instance: dict[str, list[tuple[str, float]]] = {k: [] for k in self._components}
        for path, value in self._values.items():
            instance, name = path.split(".")
            by_instance.setdefault(instance, []).append((name, value))
        for instance, entries in by_instance.items():
            if lines:
                lines.append("")
            lines.append(f"[{_toml_key(instance)}]")
            if instance in self._components:
                lines.append(f"{COMPONENT_KEY} = {_toml_string(self._components[instance])}")
            for name, value in entries:
                unit = self._units.get(f"{instance}.{name}")
                lines.append(f"{name} = {value!r}" + (f"  # [{unit}]" if unit else ""))
        return "\n".join(lines) + "\n"

    def __repr__(self) -> str:
        files = sorted({o.split(" [", 1)[0] for o in self._origin.values()})
        where = f" from {', '.join(files)}" if files else ""
        return f"ParameterSet({len(self)} values{where})"


def _toml_string(text: str) -> str:
    """``text`` as a TOML basic string (JSON escapes are valid TOML escapes)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_string(key)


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
                if unit in UNIT_FACTORS:  # convertible, but to another quantity
                    raise ParameterError(f"{at}: wrong dimension: {exc}") from None
                if unit in _known_units():  # the SI unit of another quantity
                    also = [u for u, (si_unit, _) in UNIT_FACTORS.items() if si_unit == decl.unit]
                    raise ParameterError(
                        f"{at}: unit '{unit}' has the wrong dimension: expected {decl.unit}"
                        + (f" (or {', '.join(also)})" if also else "")
                    ) from None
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
