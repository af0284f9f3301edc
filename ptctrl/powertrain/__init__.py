"""The assembled conventional powertrain and its drive-cycle runs."""

from ptctrl.powertrain.builder import (
    ENGINES,
    build_powertrain,
    default_parameters,
    mean_value_parameters,
    powertrain_value,
    solver_defaults,
    wire_powertrain,
)
from ptctrl.powertrain.kpi import CycleKpis, cycle_kpis
from ptctrl.powertrain.runs import CycleRun, baseline_controller, run_cycle, standstill_state

__all__ = [
    "ENGINES",
    "CycleKpis",
    "CycleRun",
    "baseline_controller",
    "build_powertrain",
    "cycle_kpis",
    "default_parameters",
    "mean_value_parameters",
    "powertrain_value",
    "run_cycle",
    "solver_defaults",
    "standstill_state",
    "wire_powertrain",
]
