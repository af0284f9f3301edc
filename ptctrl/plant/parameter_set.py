"""The :class:`ParameterSet`: values by path with the origin of each, overrides and merges,
and writing it back as TOML."""

from __future__ import annotations

import difflib
import json
import math
import numbers
import re
from collections.abc import Iterator, Mapping
from types import MappingProxyType

from ptctrl.errors import ParameterError
from ptctrl.plant.component_classes import _check_declared, _declaration, component_class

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
