"""Sensitivity of the converter characteristic to its geometry (thesis §3.2).

:func:`converter_sensitivity` scales one parameter at a time and solves every case and
speed ratio together (one batched call per stator mode, batched retries and one batched
coupling-point refinement).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.analysis.converter_characteristic.characteristic import (
    DEFAULT_FORWARD_SPEED_RATIOS,
    UNSOLVABLE_BAND,
    ConverterCharacteristic,
    characteristic_from_states,
    characteristic_quantities,
    check_pump_speed,
    check_speed_ratios,
    coupling_bracket,
    format_values,
)
from ptctrl.errors import OperatingPointError, ParameterError
from ptctrl.powertrain.converter_steady_state import CONVERTER, trim_batch

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure


#: Parameters and relative levels of the thesis's sensitivity study (§3.2).
SENSITIVITY_PARAMETERS = ("A", "r_p", "r_t", "r_s", "alpha_t", "alpha_s")
SENSITIVITY_LEVELS = (-0.5, -0.2, -0.1, 0.1, 0.2, 0.5)

#: Labels of the sensitivity parameters for plots.
PARAMETER_LABELS = {
    "A": "flow area A",
    "r_p": "pump radius r_p",
    "r_t": "turbine radius r_t",
    "r_s": "stator radius r_s",
    "alpha_t": "turbine exit angle α_t",
    "alpha_s": "stator exit angle α_s",
}

#: Thesis figure numbers (efficiency, capacity factor) of each sensitivity parameter.
THESIS_FIGURES = {
    "A": (13, 14),
    "r_p": (15, 16),
    "r_t": (17, 18),
    "r_s": (19, 20),
    "alpha_t": (21, 22),
    "alpha_s": (23, 24),
}


@dataclass(frozen=True, eq=False)
class SensitivityResult:
    """Converter characteristics with one parameter scaled at a time (thesis §3.2).

    Arrays are indexed ``[parameter, level]`` or ``[parameter, level, speed ratio]``.

    Attributes
    ----------
    parameters
        Parameter names (``"r_p"``; path ``converter.r_p``).
    levels
        Relative changes: the case value is ``nominal · (1 + level)``.
    speed_ratio
        (n_sr,) drive-range speed ratios [-].
    values
        (n_par, n_lev) perturbed parameter values [SI].
    nominal_values
        (n_par,) nominal parameter values [SI].
    efficiency, capacity_factor, torque_ratio
        (n_par, n_lev, n_sr); NaN where the case has no steady state. Where the free
        stator's steady state is not unique (a fold of the flow equation, which some
        geometries move below SR 0.95) the larger-flow branch, continued from lower speed
        ratios, is given and :attr:`notes` says so.
    stator_mode
        (n_par, n_lev, n_sr) ``"locked"``, ``"free"`` or ``""``.
    coupling_point, stall_torque_ratio, stall_capacity_factor
        (n_par, n_lev); NaN where there is none (see :attr:`notes`).
    notes
        (n_par, n_lev) why a figure is missing (``""`` if nothing is).
    nominal
        Characteristic of the nominal converter on the same grid.
    w_p
        Pump speed [rad/s].
    solved_points, batched_calls
        Steady states solved (columns × modes, including retries and the coupling
        refinement) and the number of batched solver calls that solved them.
    """

    parameters: tuple[str, ...]
    levels: tuple[float, ...]
    speed_ratio: np.ndarray
    values: np.ndarray
    nominal_values: np.ndarray
    efficiency: np.ndarray
    capacity_factor: np.ndarray
    torque_ratio: np.ndarray
    stator_mode: np.ndarray
    coupling_point: np.ndarray
    stall_torque_ratio: np.ndarray
    stall_capacity_factor: np.ndarray
    notes: np.ndarray
    nominal: ConverterCharacteristic
    w_p: float
    solved_points: int = 0
    batched_calls: int = 0

    @property
    def coupling_shift(self) -> np.ndarray:
        """(n_par, n_lev) coupling point minus the nominal one [-]."""
        return self.coupling_point - self.nominal.coupling_point

    def _index(self, parameter: str) -> int:
        name = parameter.removeprefix(f"{CONVERTER}.")
        if name not in self.parameters:
            raise ParameterError(
                f"'{parameter}' is not a parameter of this sensitivity study; "
                f"studied: {', '.join(self.parameters)}"
            )
        return self.parameters.index(name)

    def to_dataframe(self) -> pd.DataFrame:
        """Long table: one row per parameter, level and speed ratio (SI)."""
        import pandas as pd

        n_par, n_lev, n_sr = self.efficiency.shape
        grid = np.indices((n_par, n_lev, n_sr)).reshape(3, -1)
        return pd.DataFrame(
            {
                "parameter": np.array(self.parameters)[grid[0]],
                "level": np.array(self.levels)[grid[1]],
                "value": self.values[grid[0], grid[1]],
                "speed_ratio": self.speed_ratio[grid[2]],
                "efficiency": self.efficiency.ravel(),
                "capacity_factor": self.capacity_factor.ravel(),
                "torque_ratio": self.torque_ratio.ravel(),
                "stator_mode": self.stator_mode.ravel(),
            }
        )

    def coupling_table(self) -> pd.DataFrame:
        """One row per parameter and level: value, coupling point and its shift, stall TR
        and K, and a note where a figure is missing (NaN)."""
        import pandas as pd

        rows = []
        for i, name in enumerate(self.parameters):
            for j, level in enumerate(self.levels):
                rows.append(
                    {
                        "parameter": name,
                        "level": level,
                        "nominal_value": self.nominal_values[i],
                        "value": self.values[i, j],
                        "coupling_point": self.coupling_point[i, j],
                        "coupling_shift": self.coupling_shift[i, j],
                        "stall_torque_ratio": self.stall_torque_ratio[i, j],
                        "stall_capacity_factor": self.stall_capacity_factor[i, j],
                        "note": self.notes[i, j],
                    }
                )
        return pd.DataFrame(rows)

    def plot(self, parameter: str, quantity: str | None = None) -> Figure:
        """Efficiency and capacity factor vs speed ratio, one line per level.

        Parameters
        ----------
        parameter
            A studied parameter (``"r_p"`` or ``"converter.r_p"``).
        quantity
            ``"efficiency"`` or ``"capacity_factor"`` for one panel (a thesis figure of
            Figs. 3.13–3.24); ``None`` for both side by side.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from matplotlib.figure import Figure

        i = self._index(parameter)
        name = self.parameters[i]
        quantities = ("efficiency", "capacity_factor") if quantity is None else (quantity,)
        for q in quantities:
            if q not in ("efficiency", "capacity_factor"):
                raise ParameterError(
                    f"quantity must be 'efficiency' or 'capacity_factor', not {q!r}"
                )
        fig = Figure(figsize=(5.5 * len(quantities), 4.2), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(quantities)))
        labels = {
            "efficiency": "efficiency η [-]",
            "capacity_factor": "capacity factor K [rad/s/√(N·m)]",
        }
        colors = _level_colors(len(self.levels))
        for ax, q in zip(axes, quantities, strict=True):
            data = getattr(self, q)[i]
            nominal = getattr(self.nominal, q)
            for j, level in enumerate(self.levels):
                label = f"{level:+.0%}"
                if str(self.notes[i, j]).startswith("invalid parameter"):
                    label += " (out of bounds)"
                elif not np.any(np.isfinite(data[j])):
                    label += " (no steady state)"
                ax.plot(self.speed_ratio, data[j], color=colors[j], lw=1.2, label=label)
            ax.plot(self.speed_ratio, nominal, color="k", lw=2.0, label="nominal")
            ax.set_xlabel("speed ratio SR = w_t/w_p [-]")
            ax.set_ylabel(labels[q])
            ax.grid(True, alpha=0.3)
            fig_no = THESIS_FIGURES.get(name, (None, None))[0 if q == "efficiency" else 1]
            where = f" (cf. thesis Fig. 3.{fig_no})" if fig_no else ""
            ax.set_title(f"{PARAMETER_LABELS.get(name, name)}{where}", fontsize=10)
        axes[0].legend(fontsize=8, title="change")
        return fig


def _level_colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["coolwarm"]
    return [cmap(x) for x in np.linspace(0.0, 1.0, n)] if n > 1 else [cmap(0.0)]


def converter_sensitivity(
    params: Mapping[str, float] | None = None,
    *,
    levels: Sequence[float] = SENSITIVITY_LEVELS,
    parameters: Sequence[str] = SENSITIVITY_PARAMETERS,
    speed_ratios: Sequence[float] | np.ndarray | None = None,
    w_p: float = 200.0,
    friction: str = "deur",
    reverse_angles: str = "physical",
    tol: float = 1e-9,
    max_iter: int = 50,
    retries: int = 2,
) -> SensitivityResult:
    """Sensitivity of efficiency, capacity factor and coupling point to the geometry.

    Each parameter in turn is scaled by ``1 + level`` with the others nominal (thesis §3.2:
    ±10 %, ±20 %, ±50 %). All cases and speed ratios are solved together: one batched call
    per stator mode with one parameter vector per column (then batched retries and the
    batched coupling-point refinement).

    Parameters
    ----------
    params
        Nominal parameter values by path (defaults: Table 3.1).
    levels
        Relative changes [-].
    parameters
        Converter parameter names (``"r_p"`` or ``"converter.r_p"``).
    speed_ratios
        Drive-range speed ratios in ``[0, 0.975)``; default
        :data:`DEFAULT_FORWARD_SPEED_RATIOS` (96 points, 0..0.95).
    w_p, friction, reverse_angles, tol, max_iter, retries
        As in :func:`converter_characteristic`.

    Returns
    -------
    SensitivityResult
        Cases without a steady state at some speed ratios, without a coupling point below
        SR 0.975, or whose perturbed value is out of the parameter's bounds have NaN there
        and a note; they do not raise.

    Raises
    ------
    ParameterError
        Unknown parameter names or invalid nominal values.
    OperatingPointError
        Invalid speed ratios, or no steady state for the *nominal* converter.
    """
    w_p = check_pump_speed(w_p)
    sr = check_speed_ratios(DEFAULT_FORWARD_SPEED_RATIOS if speed_ratios is None else speed_ratios)
    if np.any(sr > 1.0):
        raise OperatingPointError(
            f"sensitivity speed ratios must be in the drive range (< {UNSOLVABLE_BAND[0]}); "
            f"got {format_values(sr[sr > 1.0])}"
        )
    batch = trim_batch(friction, reverse_angles, max_iter)
    p_nom = batch.parameter_vector(params)
    names = tuple(str(n).removeprefix(f"{CONVERTER}.") for n in parameters)
    levels = tuple(float(x) for x in levels)
    index = {n: i for i, n in enumerate(batch.p_names)}
    unknown = [n for n in names if f"{CONVERTER}.{n}" not in index]
    if unknown:
        known = ", ".join(n.split(".", 1)[1] for n in batch.p_names if n.startswith(CONVERTER))
        raise ParameterError(f"unknown converter parameter(s) {unknown}; known: {known}")
    base = {n: float(v) for n, v in zip(batch.p_names, p_nom, strict=True)}
    n_par, n_lev = len(names), len(levels)
    nominal_values = np.array([base[f"{CONVERTER}.{n}"] for n in names])
    values = nominal_values[:, None] * (1.0 + np.array(levels))[None, :]
    notes = np.full((n_par, n_lev), "", dtype=object)

    # case 0 is the nominal converter; cases 1.. the valid perturbations
    case_p = [p_nom]
    case_of: dict[tuple[int, int], int] = {}
    for i, name in enumerate(names):
        for j in range(n_lev):
            try:
                vec = batch.parameter_vector({**base, f"{CONVERTER}.{name}": values[i, j]})
            except ParameterError as exc:
                notes[i, j] = f"invalid parameter: {exc}"
                continue
            case_of[(i, j)] = len(case_p)
            case_p.append(vec)
    extra = np.array([0.0, UNSOLVABLE_BAND[0] - 1e-3])
    grid = np.concatenate([sr, extra])
    n_case, n_col = len(case_p), grid.size
    P = np.repeat(np.array(case_p).T, n_col, axis=1)
    all_sr = np.tile(grid, n_case)
    group = np.repeat(np.arange(n_case), n_col)
    calls0, points0 = batch.batched_calls, batch.solved_points
    states = batch.solve(
        all_sr, np.full(all_sr.size, w_p), P, group=group, tol=tol, retries=retries
    )

    # coupling points of all cases: one batched refinement
    brackets = np.array(
        [
            coupling_bracket(
                grid,
                states.locked.values["tau_s"][group == c],
                states.locked.converged[group == c],
            )
            for c in range(n_case)
        ]
    )
    coupling = batch.coupling_points(
        brackets[:, 0],
        brackets[:, 1],
        brackets[:, 2],
        brackets[:, 3],
        np.full(n_case, w_p),
        np.array(case_p).T,
        tol=tol,
    )
    derived = characteristic_quantities(states.values, all_sr)
    shape = (n_case, n_col)
    eff = derived["efficiency"].reshape(shape)
    cap = derived["capacity_factor"].reshape(shape)
    tr = derived["torque_ratio"].reshape(shape)
    modes = states.mode.reshape(shape)
    ok = states.ok.reshape(shape)
    n_sr = sr.size
    stall_col = n_sr

    if not np.all(ok[0, : n_sr + 1]):
        bad = grid[: n_sr + 1][~ok[0, : n_sr + 1]]
        raise OperatingPointError(
            f"no steady state of the nominal converter at speed ratio(s) {format_values(bad)}"
        )
    nominal_cols = np.arange(n_sr)
    nominal = characteristic_from_states(
        states,
        nominal_cols,
        coupling_point=coupling[0],
        stall={"torque_ratio": tr[0, stall_col], "capacity_factor": cap[0, stall_col]},
        w_p=w_p,
        parameters=batch.converter_values(p_nom),
    )

    def spread(arr: np.ndarray) -> np.ndarray:
        fill: Any = "" if arr.dtype.kind in "OU" else np.nan
        out = np.full((n_par, n_lev, *arr.shape[1:]), fill, dtype=arr.dtype)
        for (i, j), c in case_of.items():
            out[i, j] = arr[c]
        return out

    has = modes != ""
    status = states.status.reshape(shape)
    efficiency = spread(np.where(has, eff, np.nan)[:, :n_sr])
    capacity = spread(np.where(has, cap, np.nan)[:, :n_sr])
    torque_ratio = spread(np.where(has, tr, np.nan)[:, :n_sr])
    stator_mode = spread(modes[:, :n_sr].astype(object))
    coupling_point = spread(coupling)
    stall_tr = spread(np.where(has[:, stall_col], tr[:, stall_col], np.nan))
    stall_k = spread(np.where(has[:, stall_col], cap[:, stall_col], np.nan))
    for (i, j), c in case_of.items():
        parts = []
        for what, text in (
            ("no steady state", "no steady state"),
            ("not unique", "free-stator steady state not unique (larger-flow branch shown)"),
        ):
            where = grid[:n_sr][status[c, :n_sr] == what]
            if where.size:
                parts.append(
                    f"{text} at {where.size} of {n_sr} speed ratios "
                    f"(SR {where.min():.3g}..{where.max():.3g})"
                )
        if not has[c, stall_col]:
            parts.append("no steady state at stall")
        if not math.isfinite(coupling[c]):
            if math.isfinite(brackets[c, 0]):
                parts.append("coupling-point refinement failed")
            else:
                parts.append(f"no coupling point below SR {UNSOLVABLE_BAND[0]}")
        notes[i, j] = "; ".join(parts)
    return SensitivityResult(
        parameters=names,
        levels=levels,
        speed_ratio=sr,
        values=values,
        nominal_values=nominal_values,
        efficiency=efficiency,
        capacity_factor=capacity,
        torque_ratio=torque_ratio,
        stator_mode=stator_mode,
        coupling_point=coupling_point,
        stall_torque_ratio=stall_tr,
        stall_capacity_factor=stall_k,
        notes=notes,
        nominal=nominal,
        w_p=w_p,
        solved_points=batch.solved_points - points0,
        batched_calls=batch.batched_calls - calls0,
    )
