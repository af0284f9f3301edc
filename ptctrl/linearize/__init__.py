"""Trim and exact linearization of assembled plants."""

from ptctrl.linearize.linear_model import LinearModel, Mode, control_name
from ptctrl.linearize.linearize import jacobians, linearize
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem, find_operating_point

__all__ = [
    "LinearModel",
    "Mode",
    "OperatingPoint",
    "TrimProblem",
    "control_name",
    "find_operating_point",
    "jacobians",
    "linearize",
]
