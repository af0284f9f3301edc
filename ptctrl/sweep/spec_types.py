"""The validated sweep specification: :class:`SweepSpec`, its variables and its errors."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ptctrl.errors import ParameterError
from ptctrl.units import convert_to_si

#: Kinds of sweep.
KINDS = ("grid", "monte_carlo")

#: Largest number of cases a spec may describe (a guard against typos in ``num``).
MAX_CASES = 1_000_000

#: Table formats by file suffix.
TABLE_SUFFIXES = (".csv", ".parquet", ".pq")


class SweepSpecError(ParameterError):
    """A sweep specification is malformed: the message names the file and the key."""


@dataclass(frozen=True)
class SweepVariable:
    """One swept variable.

    Attributes
    ----------
    name
        Variable of the task (``"converter.alpha_t"``, ``"w_p"``, ``"driver.kp"``).
    unit
        Unit the values are written in (``None``: the variable's own unit).
    values
        Grid values as written (grid sweeps); empty for Monte Carlo.
    distribution
        ``"uniform"`` or ``"normal"`` (Monte Carlo); ``None`` for grids.
    a, b
        ``low, high`` (uniform) or ``mean, std`` (normal), as written.
    si_unit
        The variable's declared unit values are converted to (``None``: no conversion).
    """

    name: str
    unit: str | None = None
    values: tuple[float, ...] = ()
    distribution: str | None = None
    a: float = math.nan
    b: float = math.nan
    si_unit: str | None = None

    def to_si(self, value: float) -> float:
        """``value`` as written, in the variable's declared unit."""
        if self.unit is None or self.si_unit is None:
            return float(value)
        return convert_to_si(float(value), self.unit, self.si_unit)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: what to run, over which cases, and where the table goes.

    Build one with :func:`load_sweep_spec` (from a file) or :func:`parse_sweep_spec`.

    Attributes
    ----------
    source
        Label used in messages (the file name).
    title
        Title of the sweep.
    kind
        ``"grid"`` or ``"monte_carlo"``.
    task
        Canonical task name (a key of :data:`ptctrl.sweep.tasks.TASKS`).
    options
        Task options as written (file paths resolved against the spec's folder).
    fixed
        Values held in every case, in SI (a ``params`` file first, ``[fixed]`` on top).
    variables
        The swept variables in file order.
    samples, seed
        Monte Carlo sample count and seed (``None`` for grids).
    output
        Table file from the spec, if any.
    path
        The spec file, if it was read from one.
    description
        Free text from the file.
    """

    source: str
    title: str
    kind: str
    task: str
    options: dict[str, Any] = field(default_factory=dict)
    fixed: dict[str, float] = field(default_factory=dict)
    variables: tuple[SweepVariable, ...] = ()
    samples: int | None = None
    seed: int | None = None
    output: Path | None = None
    path: Path | None = None
    description: str = ""

    @property
    def variable_names(self) -> tuple[str, ...]:
        """Names of the swept variables (the table's case columns)."""
        return tuple(v.name for v in self.variables)

    @property
    def n_cases(self) -> int:
        """Number of cases."""
        if self.kind == "monte_carlo":
            return int(self.samples or 0)
        return math.prod(len(v.values) for v in self.variables)

    def swept_values(self) -> list[dict[str, float]]:
        """The swept variables' values (SI) of every case, in case order.

        Grid: Cartesian product, last variable fastest. Monte Carlo: ``samples`` draws
        per variable from ``numpy.random.default_rng(seed)``, variable by variable in
        file order, converted to SI after drawing. Deterministic.
        """
        names = self.variable_names
        if self.kind == "grid":
            columns = [[v.to_si(x) for x in v.values] for v in self.variables]
            return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*columns)]
        rng = np.random.default_rng(self.seed)
        n = int(self.samples or 0)
        draws = []
        for v in self.variables:
            if v.distribution == "uniform":
                raw = rng.uniform(v.a, v.b, n)
            else:
                raw = rng.normal(v.a, v.b, n)
            draws.append([v.to_si(float(x)) for x in raw])
        return [dict(zip(names, column, strict=True)) for column in zip(*draws, strict=True)]

    def cases(self) -> list[dict[str, float]]:
        """Every case's full set of values: :attr:`fixed` overridden by the swept ones."""
        return [{**self.fixed, **swept} for swept in self.swept_values()]

    def to_dict(self) -> dict[str, Any]:
        """Plain-data summary (for JSON)."""
        return {
            "source": self.source,
            "title": self.title,
            "kind": self.kind,
            "task": self.task,
            "cases": self.n_cases,
            "variables": list(self.variable_names),
            "samples": self.samples,
            "seed": self.seed,
            "output": None if self.output is None else str(self.output),
        }
