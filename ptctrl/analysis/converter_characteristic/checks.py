"""Validation of the speed-ratio grid and pump speed, and number formatting for messages."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ptctrl.analysis.converter_characteristic.constants import UNSOLVABLE_BAND
from ptctrl.errors import OperatingPointError


def _check_speed_ratios(speed_ratios: Sequence[float] | np.ndarray) -> np.ndarray:
    sr = np.atleast_1d(np.asarray(speed_ratios, dtype=float))
    if sr.ndim != 1 or sr.size == 0:
        raise OperatingPointError("speed_ratios must be a non-empty 1-D sequence")
    bad = sr[~np.isfinite(sr)]
    if bad.size:
        raise OperatingPointError(f"speed ratios must be finite, not {bad.tolist()}")
    negative = sr[sr < 0.0]
    if negative.size:
        raise OperatingPointError(
            f"speed ratio(s) {_fmt_list(negative)} below 0: the characteristic is defined for "
            "SR = w_t/w_p >= 0 (turbine not driven backwards)"
        )
    lo, hi = UNSOLVABLE_BAND
    band = sr[(sr >= lo) & (sr <= hi)]
    if band.size:
        raise OperatingPointError(
            f"speed ratio(s) {_fmt_list(band)} in the band {lo}..{hi} around SR = 1, where the "
            "free-stator steady state is not unique (fold and zero-flow equilibria): not "
            "solvable; use SR < 0.975 or SR > 1.02"
        )
    return sr


def _check_pump_speed(w_p: float) -> float:
    w = float(w_p)
    if not math.isfinite(w) or w <= 0.0:
        raise OperatingPointError(f"pump speed w_p must be a positive number [rad/s], not {w_p!r}")
    return w


def _fmt_list(values: np.ndarray, limit: int = 10) -> str:
    """``0.1, 0.2`` or, for many values, ``0, 0.01, ..., 2.5 (126 values)``."""
    v = np.atleast_1d(values)
    if v.size <= limit:
        return ", ".join(f"{x:.6g}" for x in v)
    head = ", ".join(f"{x:.6g}" for x in v[: limit - 2])
    return f"{head}, ..., {v[-1]:.6g} ({v.size} values)"


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
