"""Symbolic acausal plants: components, connections, assembly into named DAEs."""

from ptctrl.plant.builder import PlantBuilder
from ptctrl.plant.component import Component, Equations, Mode, Parameter, Variable
from ptctrl.plant.connectors import Flange, RealInput, RealOutput, TFlange
from ptctrl.plant.dae import ModeDae
from ptctrl.plant.plant import ParameterInfo, Plant

__all__ = [
    "Component",
    "Equations",
    "Flange",
    "Mode",
    "ModeDae",
    "Parameter",
    "ParameterInfo",
    "Plant",
    "PlantBuilder",
    "RealInput",
    "RealOutput",
    "TFlange",
    "Variable",
]
