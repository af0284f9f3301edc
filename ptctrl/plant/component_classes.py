"""Component classes by name, for parameter files that name their ``component`` class,
and the parameter declarations of a class."""

from __future__ import annotations

import difflib
import importlib

from ptctrl.errors import ParameterError
from ptctrl.plant.component import Component, Parameter
from ptctrl.units import UNIT_FACTORS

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
