"""Simulation of assembled plants: hybrid integration with events, results."""

from ptctrl.sim.inputs import InputSignal, as_signal
from ptctrl.sim.result import SimulationResult
from ptctrl.sim.simulate import simulate
from ptctrl.sim.simulator import Event, Simulator, SolverOptions

__all__ = [
    "Event",
    "InputSignal",
    "SimulationResult",
    "Simulator",
    "SolverOptions",
    "as_signal",
    "simulate",
]
