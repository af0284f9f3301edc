"""The result of a sweep: one table in case order, how it was run, and writing it."""

from __future__ import annotations

import importlib.util
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ptctrl.errors import PtctrlError
from ptctrl.sweep.spec_types import TABLE_SUFFIXES, SweepSpec

if TYPE_CHECKING:
    import pandas as pd

#: Columns after the outputs: ``"ok"``/``"failed"``, exception type and message.
STATUS_COLUMNS = ("status", "error_type", "error_message")


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The table of a sweep and how it was run.

    Attributes
    ----------
    spec
        The sweep.
    table
        One row per case in case order: ``case``, the swept variables (SI), the task's
        outputs (NaN where the case failed), ``status``, ``error_type``,
        ``error_message``.
    backend
        ``"local"`` (process pool), ``"in-process"`` or ``"dask"``.
    workers
        Worker processes used.
    wall_time_s
        Wall-clock time of the whole sweep [s].
    scheduler
        Address of the Dask scheduler (``""`` otherwise).
    """

    spec: SweepSpec
    table: pd.DataFrame
    backend: str
    workers: int
    wall_time_s: float
    scheduler: str = ""
    outputs: tuple[str, ...] = field(default=())

    @property
    def n_cases(self) -> int:
        return len(self.table)

    @property
    def n_failed(self) -> int:
        return int((self.table["status"] != "ok").sum())

    @property
    def n_ok(self) -> int:
        return self.n_cases - self.n_failed

    def failures(self) -> pd.DataFrame:
        """Rows of the failed cases."""
        return self.table[self.table["status"] != "ok"]

    def write(self, path: str | os.PathLike[str] | None = None) -> Path:
        """Write the table (CSV or Parquet by suffix; default :func:`default_output`)."""
        return write_table(self.table, Path(path) if path else default_output(self.spec))

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (for JSON): counts, backend, timing, failures by type."""
        by_type: dict[str, int] = {}
        for name in self.failures()["error_type"]:
            by_type[name] = by_type.get(name, 0) + 1
        return {
            **self.spec.to_dict(),
            "ok": self.n_ok,
            "failed": self.n_failed,
            "failures_by_type": by_type,
            "backend": self.backend,
            "scheduler": self.scheduler or None,
            "workers": self.workers,
            "wall_time_s": self.wall_time_s,
            "outputs": list(self.outputs),
        }

    def records(self) -> list[dict[str, Any]]:
        """Rows as JSON-ready dicts (NaN as ``None``)."""
        out = []
        for row in self.table.to_dict(orient="records"):
            out.append(
                {
                    k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in row.items()
                }
            )
        return out


def parquet_available() -> bool:
    """True if pandas can write Parquet here (pyarrow or fastparquet installed)."""
    return any(importlib.util.find_spec(m) is not None for m in ("pyarrow", "fastparquet"))


def default_output(spec: SweepSpec) -> Path:
    """The spec's ``output``, else ``<spec name>.parquet`` (with pyarrow) or ``.csv``."""
    if spec.output is not None:
        return spec.output
    stem = spec.path.stem if spec.path is not None else "sweep"
    return Path(f"{stem}.parquet" if parquet_available() else f"{stem}.csv")


def write_table(table: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write ``table`` as CSV (``.csv``) or Parquet (``.parquet``, ``.pq``).

    Raises
    ------
    PtctrlError
        Unknown suffix, or Parquet without pyarrow/fastparquet.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in TABLE_SUFFIXES:
        raise PtctrlError(
            f"{path}: unknown table format {suffix or '(none)'!r}; use {', '.join(TABLE_SUFFIXES)}"
        )
    if suffix != ".csv" and not parquet_available():
        raise PtctrlError(f"{path}: writing Parquet needs pyarrow (pip install pyarrow)")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".csv":
        table.to_csv(path, index=False)
    else:
        table.to_parquet(path, index=False)
    return path


def case_table(
    spec: SweepSpec,
    swept: Sequence[Mapping[str, float]],
    outputs: Sequence[str],
    results: Sequence[Mapping[str, Any]],
) -> pd.DataFrame:
    """The sweep's table: one row per case, in case order.

    Parameters
    ----------
    spec
        The sweep.
    swept
        Values of the swept variables of each case, in case order.
    outputs
        The task's output columns.
    results
        One result per case, in any order (:func:`~ptctrl.sweep.runner.evaluate_case`).

    Returns
    -------
    pandas.DataFrame
        Columns ``case``, the swept variables, the outputs (NaN where a case failed) and
        :data:`STATUS_COLUMNS`.
    """
    import numpy as np
    import pandas as pd

    by_case = {int(r["case"]): r for r in results}
    n = len(swept)
    columns: dict[str, Any] = {"case": np.arange(n, dtype=np.int64)}
    for name in spec.variable_names:
        columns[name] = np.array([s[name] for s in swept], dtype=float)
    for name in outputs:
        columns[name] = np.array(
            [by_case[i]["outputs"].get(name, math.nan) for i in range(n)], dtype=float
        )
    for name in STATUS_COLUMNS:
        columns[name] = [str(by_case[i][name]) for i in range(n)]
    return pd.DataFrame(columns)
