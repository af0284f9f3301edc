"""Run a sweep: evaluate every case on a local process pool or a Dask cluster.

Tasks (the evaluators a sweep runs, :data:`TASKS`) are described in
:mod:`ptctrl.sweep.tasks`; the backends are in :mod:`ptctrl.sweep.backends` and the result
table in :mod:`ptctrl.sweep.results`. Their public names are importable from here too.

Every case runs in a worker; an exception there is recorded in the case's row
(``status = "failed"``, ``error_type``, ``error_message``) and never stops the sweep.
Rows are in case order whatever the order of completion, so the table does not depend
on the backend or the number of workers.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from ptctrl.errors import PtctrlError
from ptctrl.sweep.backends import Payload as Payload
from ptctrl.sweep.backends import (
    _default_workers,
    _progress_bar,
    _run_dask,
    _run_in_process,
    _run_local,
    evaluate_case,
)
from ptctrl.sweep.results import (
    STATUS_COLUMNS,
    SweepResult,
    _table,
    default_output,
    parquet_available,
    write_table,
)
from ptctrl.sweep.task_base import SweepTask, TaskVariable
from ptctrl.sweep.tasks import (
    TASK_ALIASES,
    TASKS,
    ConverterCharacteristicTask,
    CycleTask,
    OperatingPointTask,
    make_task,
)

if TYPE_CHECKING:
    from ptctrl.sweep.spec_types import SweepSpec

__all__ = [
    "STATUS_COLUMNS",
    "TASKS",
    "TASK_ALIASES",
    "ConverterCharacteristicTask",
    "CycleTask",
    "OperatingPointTask",
    "SweepResult",
    "SweepTask",
    "TaskVariable",
    "default_output",
    "evaluate_case",
    "make_task",
    "parquet_available",
    "run_sweep",
    "write_table",
]


def run_sweep(
    spec: SweepSpec,
    *,
    scheduler: Any = None,
    workers: int | None = None,
    progress: bool | None = None,
    connect_timeout: float = 10.0,
) -> SweepResult:
    """Run every case of ``spec`` and gather one table.

    Parameters
    ----------
    spec
        The sweep (:func:`~ptctrl.sweep.spec.load_sweep_spec`).
    scheduler
        Address of an existing Dask scheduler (``"tcp://10.0.0.5:8786"``) or a
        ``distributed.Client``; ``None`` runs on a local process pool.
    workers
        Local pool size (default: the CPUs available, at most the number of cases);
        ``0`` evaluates the cases in this process, one after the other. Ignored with a
        scheduler (the cluster has its own workers).
    progress
        Show a tqdm progress bar on stderr; ``None``: when tqdm is installed and stderr
        is a terminal.
    connect_timeout
        Seconds to wait for the Dask scheduler.

    Returns
    -------
    SweepResult
        The table in case order; failures are rows with ``status = "failed"``.

    Raises
    ------
    PtctrlError
        The Dask scheduler cannot be reached, dask/tqdm is missing where needed, or the
        task cannot be built.

    Notes
    -----
    The local pool starts its workers from a fork server (spawned processes where there
    is none), never by forking the caller; as with any ``multiprocessing`` code, a
    script that calls this at import time needs an ``if __name__ == "__main__":`` guard.
    On a Dask cluster, every worker needs ptctrl installed; use one thread per worker
    (``--nthreads 1``) so that cases do not compete for the GIL. Tables are identical on
    every backend: each case is evaluated on its own, in a fresh or reused worker, by the
    same deterministic code.
    """
    task = make_task(spec.task, spec.options, source=spec.source)
    outputs = task.outputs()
    swept = spec.swept_values()
    payloads: list[Payload] = [
        (spec.task, dict(spec.options), n, {**spec.fixed, **values})
        for n, values in enumerate(swept)
    ]
    bar = _progress_bar(progress, len(payloads), spec.title[:32])
    t0 = time.perf_counter()
    address = ""
    try:
        if scheduler is not None:
            results, n_workers, address = _run_dask(scheduler, payloads, bar, connect_timeout)
            backend = "dask"
        elif workers == 0 or not payloads:
            results, n_workers, backend = _run_in_process(payloads, bar), 0, "in-process"
        else:
            if workers is not None and workers < 0:
                raise PtctrlError(f"workers must be >= 0, not {workers}")
            n_workers = min(workers or _default_workers(), len(payloads))
            results, backend = _run_local(payloads, n_workers, bar), "local"
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    return SweepResult(
        spec=spec,
        table=_table(spec, swept, outputs, results),
        backend=backend,
        workers=n_workers,
        wall_time_s=wall,
        scheduler=address,
        outputs=tuple(outputs),
    )
