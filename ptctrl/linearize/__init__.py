"""Trim and linearization of assembled plants."""

from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem, find_operating_point

__all__ = ["OperatingPoint", "TrimProblem", "find_operating_point"]
