"""Hydrodynamic torque converter: fluid equations and the acausal component."""

from ptctrl.plant.converter.hydrodynamics import Geometry, blend, forward_branch, reverse_branch
from ptctrl.plant.converter.torque_converter import TorqueConverter

__all__ = ["Geometry", "TorqueConverter", "blend", "forward_branch", "reverse_branch"]
