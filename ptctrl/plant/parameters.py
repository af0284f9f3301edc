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

The set is :mod:`ptctrl.plant.parameter_set`, reading files
:mod:`ptctrl.plant.parameter_files` and the component-class lookup
:mod:`ptctrl.plant.component_classes`; their public names are importable from here too.
"""

from __future__ import annotations

from ptctrl.plant.component_classes import COMPONENT_PACKAGES as COMPONENT_PACKAGES
from ptctrl.plant.component_classes import component_class
from ptctrl.plant.parameter_files import (
    load_parameters,
    packaged_parameter_file,
    packaged_parameter_files,
    parse_set_option,
    validate_parameter_file,
)
from ptctrl.plant.parameter_set import COMPONENT_KEY as COMPONENT_KEY
from ptctrl.plant.parameter_set import ParameterSet

__all__ = [
    "ParameterSet",
    "component_class",
    "load_parameters",
    "packaged_parameter_file",
    "packaged_parameter_files",
    "parse_set_option",
    "validate_parameter_file",
]
