"""Trim and exact linearization of assembled plants."""

from ptctrl.linearize.frequency import (
    FrequencyResponse,
    Zpk,
    cancel_pairs,
    frequency_response,
    normalised,
    zpk,
)
from ptctrl.linearize.linear_model import LinearModel, Mode, control_name
from ptctrl.linearize.linearize import jacobians, linearize
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem, find_operating_point

__all__ = [
    "FrequencyResponse",
    "LinearModel",
    "Mode",
    "OperatingPoint",
    "TrimProblem",
    "Zpk",
    "cancel_pairs",
    "control_name",
    "find_operating_point",
    "frequency_response",
    "jacobians",
    "linearize",
    "normalised",
    "zpk",
]
