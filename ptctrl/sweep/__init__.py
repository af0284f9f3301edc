"""Sweeps at scale: grids and Monte Carlo samples of cases, run on a local process pool
or an existing Dask cluster, gathered into one table (``ptctrl sweep SPEC.toml``).

>>> from ptctrl.sweep import load_sweep_spec, packaged_sweep_spec, run_sweep
>>> spec = load_sweep_spec(packaged_sweep_spec("converter_blade_angles"))
>>> result = run_sweep(spec, workers=0)            # doctest: +SKIP
>>> result.table[["converter.alpha_t", "coupling_point"]]  # doctest: +SKIP
"""

from ptctrl.sweep.runner import (
    TASK_ALIASES,
    TASKS,
    SweepResult,
    SweepTask,
    TaskVariable,
    default_output,
    evaluate_case,
    make_task,
    run_sweep,
    write_table,
)
from ptctrl.sweep.spec import (
    KINDS,
    SweepSpec,
    SweepSpecError,
    SweepVariable,
    load_sweep_spec,
    packaged_sweep_spec,
    packaged_sweep_specs,
    parse_sweep_spec,
)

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
