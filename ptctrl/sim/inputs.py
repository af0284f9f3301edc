"""Input signals for simulation: constants, tables and Python callables of time."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ptctrl.errors import SimulationError

__all__ = ["InputSignal", "as_signal", "input_vector"]

SignalLike = float | int | Callable[[float], float] | tuple[Sequence[float], Sequence[float]]


@dataclass(frozen=True)
class InputSignal:
    """One input as a function of time; tables interpolate linearly and hold the ends."""

    name: str
    constant: float | None = None
    table_t: np.ndarray | None = None
    table_v: np.ndarray | None = None
    function: Callable[[float], float] | None = None

    def __call__(self, t: float) -> float:
        if self.constant is not None:
            return self.constant
        if self.table_t is not None:
            return float(np.interp(t, self.table_t, self.table_v))  # type: ignore[arg-type]
        value = float(self.function(t))  # type: ignore[misc]
        if not np.isfinite(value):
            raise SimulationError(f"input '{self.name}' is {value} at t = {t:.9g} s")
        return value

    @property
    def breakpoints(self) -> np.ndarray:
        """Times where a table changes slope (the simulator steps onto them)."""
        return self.table_t if self.table_t is not None else np.zeros(0)


def as_signal(name: str, value: SignalLike) -> InputSignal:
    """Turn a constant, a ``(times, values)`` table or a callable into an InputSignal."""
    if isinstance(value, int | float | np.floating | np.integer):
        c = float(value)
        if not np.isfinite(c):
            raise SimulationError(f"input '{name}' is {c}")
        return InputSignal(name, constant=c)
    if callable(value):
        return InputSignal(name, function=value)
    try:
        times, values = value
        t = np.asarray(times, dtype=float)
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SimulationError(
            f"input '{name}': expected a number, a callable f(t) or a (times, values) table"
        ) from None
    if t.ndim != 1 or t.shape != v.shape or len(t) < 1:
        raise SimulationError(f"input '{name}': times and values must be 1-D of equal length")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(v)):
        raise SimulationError(f"input '{name}': table times must increase and all be finite")
    return InputSignal(name, table_t=t, table_v=v)


def input_vector(names: Sequence[str], signals: Mapping[str, InputSignal], t: float) -> np.ndarray:
    """Values of the plant inputs ``names`` at time ``t``."""
    return np.array([signals[n](t) for n in names], dtype=float)
