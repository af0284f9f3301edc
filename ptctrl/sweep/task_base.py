"""Base of the sweep tasks: validated options, the variables a case may set, outputs."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from ptctrl.sweep.spec_types import SweepSpecError

if TYPE_CHECKING:
    from ptctrl.plant.plant import Plant


@dataclass(frozen=True)
class TaskVariable:
    """A variable a task accepts: its SI unit (``None``: no unit conversion) and a doc."""

    unit: str | None
    doc: str = ""


class SweepTask:
    """Base of the sweep tasks: validated options, variables, outputs, ``evaluate``.

    Parameters
    ----------
    options
        The spec's ``[options]`` table.
    source
        Spec file name for error messages.

    Raises
    ------
    SweepSpecError
        Unknown or invalid options (naming ``[options] <key>`` and the file).
    """

    #: Task name used in specs.
    name: ClassVar[str] = ""
    #: Known options and their defaults.
    option_defaults: ClassVar[dict[str, Any]] = {}
    #: Options that may name a file (resolved against the spec's folder).
    path_options: ClassVar[tuple[str, ...]] = ()

    def __init__(self, options: Mapping[str, Any], source: str = "<sweep spec>") -> None:
        self.source = source
        for key in options:
            if key not in self.option_defaults:
                import difflib

                close = difflib.get_close_matches(key, list(self.option_defaults), n=3)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise SweepSpecError(
                    f"{source}: [options] unknown option '{key}' of task '{self.name}'{hint}; "
                    f"known: {', '.join(self.option_defaults) or 'none'}"
                )
        self.options = {**self.option_defaults, **options}

    @classmethod
    def resolve_paths(cls, options: dict[str, Any], base: Path) -> dict[str, Any]:
        """Options with relative file names of :attr:`path_options` made absolute
        against ``base`` (when such a file exists there)."""
        out = dict(options)
        for key in cls.path_options:
            value = out.get(key)
            if isinstance(value, str) and not Path(value).is_absolute():
                candidate = base / value
                if candidate.is_file():
                    out[key] = str(candidate.resolve())
        return out

    def variables(self) -> dict[str, TaskVariable]:
        """Variables a case may set, by name."""
        raise NotImplementedError

    def outputs(self) -> tuple[str, ...]:
        """Output columns, in table order."""
        raise NotImplementedError

    def evaluate(self, values: Mapping[str, float]) -> dict[str, float]:
        """Outputs of one case (``values``: variables by name, SI)."""
        raise NotImplementedError

    # -- option helpers ---------------------------------------------------------------------
    def _error(self, key: str, message: str) -> SweepSpecError:
        return SweepSpecError(f"{self.source}: [options] {key}: {message}")

    def _float(self, key: str, *, positive: bool = False) -> float:
        value = self.options[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self._error(key, f"must be a number, not {value!r}")
        value = float(value)
        if not math.isfinite(value) or (positive and value <= 0.0):
            raise self._error(key, f"must be {'positive and ' if positive else ''}finite")
        return value

    def _str(self, key: str, choices: Sequence[str] | None = None) -> str:
        value = self.options[key]
        if not isinstance(value, str):
            raise self._error(key, f"must be a string, not {value!r}")
        if choices is not None and value not in choices:
            raise self._error(key, f"{value!r} is not one of {', '.join(choices)}")
        return value

    def _table(self, key: str) -> dict[str, Any]:
        value = self.options[key]
        if not isinstance(value, Mapping):
            raise self._error(key, f"must be a table, not {value!r}")
        return _flatten(value)

    def _names(self, key: str) -> list[str] | None:
        value = self.options[key]
        if value is None:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self._error(key, f"must be a list of names, not {value!r}")
        return list(value)


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables of dotted keys as one level of ``"a.b.c"`` keys."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _plant_variables(plant: Plant) -> dict[str, TaskVariable]:
    return {
        p.path: TaskVariable(p.unit, p.declaration.doc or "plant parameter")
        for p in plant.parameters
    }


def _path_unit(plant: Plant, path: str) -> str | None:
    """SI unit of a state, algebraic variable, port variable or input of ``plant``."""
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
