"""Where the cases run: one case in a worker (never raising), the progress bar, and the
in-process, local process-pool and Dask backends."""

from __future__ import annotations

import importlib.util
import multiprocessing
import os
import sys
import uuid
from collections.abc import Mapping, Sequence
from typing import Any

from ptctrl.errors import PtctrlError
from ptctrl.sweep.tasks import make_task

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


def _progress_bar(progress: bool | None, total: int, desc: str) -> Any:
    """A tqdm bar on stderr; ``None``: only if tqdm is installed and stderr is a terminal."""
    if progress is False:
        return _NoProgress()
    available = importlib.util.find_spec("tqdm") is not None
    if progress is None and not (available and sys.stderr.isatty()):
        return _NoProgress()
    if not available:
        raise PtctrlError(f"the progress bar needs tqdm: {_DASK_HINT}")
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="case", file=sys.stderr, dynamic_ncols=True)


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
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context())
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
