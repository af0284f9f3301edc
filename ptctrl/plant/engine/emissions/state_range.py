"""The states at which the equilibrium's numpy wrapper answers: checks that name a bad value.

``T`` [K] within the NASA-7 data, ``p`` [Pa] positive and finite, ``Φ`` [1] in the range
the brief accepts (the solver itself converges on 0.4–1.8).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ptctrl.errors import ParameterError

__all__ = ["PHI_RANGE", "T_RANGE", "validate_state"]

#: Equivalence ratios accepted by the numpy wrapper [1] (brief; the solver converges on 0.4–1.8).
PHI_RANGE = (0.5, 1.6)
#: Temperatures accepted by the numpy wrapper [K]: the range of the NASA-7 data.
T_RANGE = (300.0, 3500.0)


def _check(label: str, value: np.ndarray, unit: str, lo: float, hi: float, what: str) -> None:
    arr = np.asarray(value, dtype=float)
    ok = np.isfinite(arr) & (arr >= lo) & (arr <= hi)
    if not ok.all():
        bad = float(arr[~ok].flat[0]) if arr.ndim else float(arr)
        raise ParameterError(f"equilibrium: {label} = {bad:g}{unit} {what}")


def validate_state(
    T: ArrayLike, p: ArrayLike, phi: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check and broadcast ``T`` [K], ``p`` [Pa], ``Φ`` [1]; ParameterError names a bad value.

    ``T`` must be positive and lie in :data:`T_RANGE` (the range of the NASA-7 data), ``p``
    be positive and finite, ``Φ`` lie in :data:`PHI_RANGE`.
    """
    arrays = []
    for label, value in (("T", T), ("p", p), ("phi", phi)):
        try:
            arrays.append(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise ParameterError(f"equilibrium: {label} must be a number, got {value!r}") from None
    try:
        t_arr, p_arr, phi_arr = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(str(a.shape) for a in arrays)
        raise ParameterError(f"equilibrium: T, p, phi do not broadcast ({shapes})") from None
    _check("temperature T", t_arr, " K", np.nextafter(0.0, 1.0), np.inf, "must be > 0")
    _check(
        "temperature T",
        t_arr,
        " K",
        *T_RANGE,
        f"is outside the range of the thermodynamic data, {T_RANGE[0]:g}–{T_RANGE[1]:g} K",
    )
    _check("pressure p", p_arr, " Pa", np.nextafter(0.0, 1.0), np.inf, "must be > 0 and finite")
    _check(
        "equivalence ratio phi",
        phi_arr,
        "",
        *PHI_RANGE,
        f"is outside {PHI_RANGE[0]:g}–{PHI_RANGE[1]:g}",
    )
    return t_arr, p_arr, phi_arr
