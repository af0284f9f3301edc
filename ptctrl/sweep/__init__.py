"""Sweeps at scale: grids and Monte Carlo samples of cases, run on a local process pool
or an existing Dask cluster, gathered into one table (``ptctrl sweep SPEC.toml``).

>>> from ptctrl.sweep import load_sweep_spec, packaged_sweep_spec, run_sweep
>>> spec = load_sweep_spec(packaged_sweep_spec("converter_blade_angles"))
>>> result = run_sweep(spec, workers=0)            # doctest: +SKIP
>>> result.table[["converter.alpha_t", "coupling_point"]]  # doctest: +SKIP
"""

from ptctrl.sweep.results import SweepResult, default_output, write_table
from ptctrl.sweep.runner import evaluate_case, run_sweep
from ptctrl.sweep.spec import (
    load_sweep_spec,
    packaged_sweep_spec,
    packaged_sweep_specs,
    parse_sweep_spec,
)
from ptctrl.sweep.spec_types import KINDS, SweepSpec, SweepSpecError, SweepVariable
from ptctrl.sweep.tasks import TASK_ALIASES, TASKS, SweepTask, TaskVariable, make_task

__all__ = [
    "KINDS",
    "TASKS",
    "TASK_ALIASES",
    "SweepResult",
    "SweepSpec",
    "SweepSpecError",
    "SweepTask",
    "SweepVariable",
    "TaskVariable",
    "default_output",
    "evaluate_case",
    "load_sweep_spec",
    "make_task",
    "packaged_sweep_spec",
    "packaged_sweep_specs",
    "parse_sweep_spec",
    "run_sweep",
    "write_table",
]
