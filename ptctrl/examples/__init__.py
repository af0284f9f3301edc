"""Runnable example plants (as Modelica's ``Examples`` packages): each returns a plant,
its parameters and its inputs, ready for :func:`ptctrl.sim.simulate`."""

from ptctrl.examples.converter_dyno import converter_dynamometer
from ptctrl.examples.rigs import Example, clutch_engagement, dynamometer_speed_hold

__all__ = [
    "Example",
    "clutch_engagement",
    "converter_dynamometer",
    "dynamometer_speed_hold",
]
