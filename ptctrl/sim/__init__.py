"""Simulation of assembled plants: hybrid integration with events, results."""

from ptctrl.sim.closed_loop import Action, ClosedLoopResult, Controller, simulate_closed_loop
from ptctrl.sim.inputs import InputSignal, as_signal
from ptctrl.sim.options import Event, SolverOptions
from ptctrl.sim.result import SimulationResult
from ptctrl.sim.simulate import simulate
from ptctrl.sim.simulator import Simulator

__all__ = [
    "Action",
    "ClosedLoopResult",
    "Controller",
    "Event",
    "InputSignal",
    "SimulationResult",
    "Simulator",
    "SolverOptions",
    "as_signal",
    "simulate",
    "simulate_closed_loop",
]
