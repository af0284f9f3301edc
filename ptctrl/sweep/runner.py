"""Run a sweep: evaluate every case on a local process pool or a Dask cluster.

Tasks (the evaluators a sweep runs, :data:`~ptctrl.sweep.tasks.TASKS`) are described in
:mod:`ptctrl.sweep.tasks` and the result table in :mod:`ptctrl.sweep.results`; this module
holds the backends: one case in a worker (never raising), the progress bar, and the
in-process, local process-pool and Dask backends.

Every case runs in a worker; an exception there is recorded in the case's row
(``status = "failed"``, ``error_type``, ``error_message``) and never stops the sweep.
Rows are in case order whatever the order of completion, so the table does not depend
on the backend or the number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
import time
import uuid
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ptctrl.errors import PtctrlError
from ptctrl.progress import Progress, set_quiet
from ptctrl.sweep.results import SweepResult, case_table
from ptctrl.sweep.tasks import make_task

if TYPE_CHECKING:
    from ptctrl.sweep.spec_types import SweepSpec

__all__ = ["Payload", "evaluate_case", "run_sweep"]

_DASK_HINT = "pip install 'ptctrl[sweep]' (or: pip install 'dask[distributed]' tqdm)"


# -- one case ---------------------------------------------------------------------------------
def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def evaluate_case(
    task: str, options: Mapping[str, Any], index: int, values: Mapping[str, float]
) -> dict[str, Any]:
    """Evaluate one case in a worker; never raises.

    Parameters
    ----------
    task, options
        Task name and options (the task is built once per worker process).
    index
        Case number (returned with the result).
    values
        The case's variables by name (SI).

    Returns
    -------
    dict
        ``{"case", "status", "outputs", "error_type", "error_message"}``; ``status`` is
        ``"ok"`` or ``"failed"`` (any exception, with its type name and message).
    """
    try:
        outputs = make_task(task, options).evaluate(values)
        return {
            "case": index,
            "status": "ok",
            "outputs": {k: float(v) for k, v in outputs.items()},
            "error_type": "",
            "error_message": "",
        }
    except Exception as exc:  # recorded per case, never fatal
        return _failure(index, exc)


def _failure(index: int, exc: BaseException) -> dict[str, Any]:
    return {
        "case": index,
        "status": "failed",
        "outputs": {},
        "error_type": type(exc).__name__,
        "error_message": _one_line(str(exc)) or repr(exc),
    }


# -- progress ---------------------------------------------------------------------------------
class _NoProgress:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


class _CaseProgress:
    """Cases done on a :class:`~ptctrl.progress.Progress` (``update(1)`` per case)."""

    def __init__(self, total: int, desc: str) -> None:
        self._bar = Progress(total, desc, unit="cases")
        self._done = 0

    def update(self, n: int = 1) -> None:
        self._done += n
        self._bar.update(self._done)

    def close(self) -> None:
        self._bar.close()


def _progress_bar(progress: bool | None, total: int, desc: str) -> Any:
    """Progress on stderr (:mod:`ptctrl.progress`: a bar on a terminal, sparse lines
    otherwise); ``False``: none."""
    if progress is False:
        return _NoProgress()
    return _CaseProgress(total, desc)


# -- backends ---------------------------------------------------------------------------------
def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


Payload = tuple[str, dict[str, Any], int, dict[str, float]]


def _run_in_process(payloads: Sequence[Payload], bar: Any) -> list[dict[str, Any]]:
    results = []
    for payload in payloads:
        results.append(evaluate_case(*payload))
        bar.update(1)
    return results


#: Modules the fork server imports once, so that workers start with them loaded.
_PRELOAD = ("__main__", "ptctrl.sweep.runner", "ptctrl.analysis.converter_characteristic")


def _pool_context() -> multiprocessing.context.BaseContext:
    """Start method of the local pool: a fork server where there is one, else spawn.

    Workers never fork the calling process (which may run threads, e.g. a Dask client),
    and the fork server imports ptctrl once instead of once per worker.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(_PRELOAD))
        return context
    return multiprocessing.get_context("spawn")


def _run_local(payloads: Sequence[Payload], workers: int, bar: Any) -> list[dict[str, Any]]:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: list[dict[str, Any] | None] = [None] * len(payloads)
    # the workers' own simulations report nothing: the sweep's bar is the progress
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=_pool_context(), initializer=set_quiet, initargs=(True,)
    )
    try:
        futures = {pool.submit(evaluate_case, *p): n for n, p in enumerate(payloads)}
        for future in as_completed(futures):
            n = futures[future]
            try:
                results[n] = future.result()
            except Exception as exc:  # a worker died (BrokenProcessPool) or unpicklable
                results[n] = _failure(payloads[n][2], exc)
            bar.update(1)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return [r for r in results if r is not None]


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise PtctrlError(f"--scheduler needs dask.distributed: {_DASK_HINT}") from None
    return distributed


def _run_dask(
    scheduler: Any, payloads: Sequence[Payload], bar: Any, timeout: float
) -> tuple[list[dict[str, Any]], int, str]:
    distributed = _import_distributed()
    own = isinstance(scheduler, str)
    if own:
        try:
            client = distributed.Client(scheduler, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise PtctrlError(
                f"cannot connect to the Dask scheduler at {scheduler}: {_one_line(str(exc))}"
            ) from None
    else:
        client = scheduler
    try:
        address = str(client.scheduler.address)
        n_workers = len(client.scheduler_info().get("workers", {}))
        prefix = f"ptctrl-sweep-{uuid.uuid4().hex[:12]}"
        futures = [
            client.submit(evaluate_case, *p, key=f"{prefix}-{n}", pure=False)
            for n, p in enumerate(payloads)
        ]
        position = {f.key: n for n, f in enumerate(futures)}
        results: list[dict[str, Any] | None] = [None] * len(payloads)
        for future in distributed.as_completed(futures, loop=client.loop):
            n = position[future.key]
            try:
                results[n] = future.result()
            except Exception as exc:  # KilledWorker, unpicklable result, worker import error
                results[n] = _failure(payloads[n][2], exc)
            bar.update(1)
        return [r for r in results if r is not None], n_workers, address
    finally:
        if own:
            client.close()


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
        ``False``: no progress on stderr (else :mod:`ptctrl.progress`: a bar on a
        terminal, a line every few seconds otherwise).
    connect_timeout
        Seconds to wait for the Dask scheduler.

    Returns
    -------
    SweepResult
        The table in case order; failures are rows with ``status = "failed"``.

    Raises
    ------
    PtctrlError
        The Dask scheduler cannot be reached, dask is missing where needed, or the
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
        table=case_table(spec, swept, outputs, results),
        backend=backend,
        workers=n_workers,
        wall_time_s=wall,
        scheduler=address,
        outputs=tuple(outputs),
    )
