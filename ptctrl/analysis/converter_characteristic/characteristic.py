"""The converter's steady-state characteristic at a fixed pump speed.

:func:`converter_characteristic` trims every speed ratio in one batched call per stator
mode (:mod:`~ptctrl.powertrain.converter_steady_state`), lets the one-way clutch
choose the mode, refines the coupling point and derives torque ratio, capacity factor and
efficiency (:func:`characteristic_quantities`). The sensitivity study
(:mod:`~ptctrl.analysis.converter_characteristic.sensitivity`) builds its nominal
characteristic and its per-case figures from the same functions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.errors import OperatingPointError
from ptctrl.powertrain.converter_steady_state import SteadyStates, trim_batch

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

#: Speed ratios where the free-stator steady state is not unique (fold of the flow
#: equation and a band of zero-flow equilibria around SR = 1, Table 3.1 converter): no
#: characteristic point is computed there.
UNSOLVABLE_BAND = (0.975, 1.02)

#: Default drive-range speed ratios (96 points, 0..0.95).
DEFAULT_FORWARD_SPEED_RATIOS = np.round(np.linspace(0.0, 0.95, 96), 12)
#: Default overrun (reverse-flow) speed ratios (30 points, 1.05..2.5).
DEFAULT_REVERSE_SPEED_RATIOS = np.round(np.linspace(1.05, 2.5, 30), 12)


def check_speed_ratios(speed_ratios: Sequence[float] | np.ndarray) -> np.ndarray:
    """The speed ratios as a 1-D float array, checked for the characteristic.

    Raises
    ------
    OperatingPointError
        An empty or non-finite grid, a speed ratio below 0, or one in
        :data:`UNSOLVABLE_BAND`, named in the message.
    """
    sr = np.atleast_1d(np.asarray(speed_ratios, dtype=float))
    if sr.ndim != 1 or sr.size == 0:
        raise OperatingPointError("speed_ratios must be a non-empty 1-D sequence")
    bad = sr[~np.isfinite(sr)]
    if bad.size:
        raise OperatingPointError(f"speed ratios must be finite, not {bad.tolist()}")
    negative = sr[sr < 0.0]
    if negative.size:
        raise OperatingPointError(
            f"speed ratio(s) {format_values(negative)} below 0: the characteristic is defined for "
            "SR = w_t/w_p >= 0 (turbine not driven backwards)"
        )
    lo, hi = UNSOLVABLE_BAND
    band = sr[(sr >= lo) & (sr <= hi)]
    if band.size:
        raise OperatingPointError(
            f"speed ratio(s) {format_values(band)} in the band {lo}..{hi} around SR = 1, where the "
            "free-stator steady state is not unique (fold and zero-flow equilibria): not "
            "solvable; use SR < 0.975 or SR > 1.02"
        )
    return sr


def check_pump_speed(w_p: float) -> float:
    """The pump speed [rad/s] as a float; :class:`OperatingPointError` unless positive."""
    w = float(w_p)
    if not math.isfinite(w) or w <= 0.0:
        raise OperatingPointError(f"pump speed w_p must be a positive number [rad/s], not {w_p!r}")
    return w


def format_values(values: np.ndarray, limit: int = 10) -> str:
    """Numbers for a message: ``0.1, 0.2`` or, for many, ``0, 0.01, ..., 2.5 (126 values)``."""
    v = np.atleast_1d(values)
    if v.size <= limit:
        return ", ".join(f"{x:.6g}" for x in v)
    head = ", ".join(f"{x:.6g}" for x in v[: limit - 2])
    return f"{head}, ..., {v[-1]:.6g} ({v.size} values)"


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def characteristic_quantities(
    values: Mapping[str, np.ndarray], speed_ratio: np.ndarray
) -> dict[str, np.ndarray]:
    """Torque ratio, capacity factor and efficiency from the signals (NaN-safe).

    Parameters
    ----------
    values
        Signals by short name; uses ``tau_p``, ``tau_t`` [N·m] and ``w_p`` [rad/s].
    speed_ratio
        Speed ratios ``w_t/w_p`` [-] of the same columns.

    Returns
    -------
    dict
        ``torque_ratio`` ``−τ_t/τ_p``, ``capacity_factor`` ``w_p/√|τ_p|`` and
        ``efficiency`` (``TR·SR`` below SR 1, ``1/(TR·SR)`` above), arrays like ``values``.
    """
    tau_p, tau_t, w_p = values["tau_p"], values["tau_t"], values["w_p"]
    with np.errstate(all="ignore"):
        tr = -tau_t / tau_p
        k = w_p / np.sqrt(np.abs(tau_p))
        eta = np.where(speed_ratio < 1.0, tr * speed_ratio, 1.0 / (tr * speed_ratio))
    return {"torque_ratio": tr, "capacity_factor": k, "efficiency": eta}


def coupling_bracket(
    sr: np.ndarray, tau_s: np.ndarray, converged: np.ndarray
) -> tuple[float, float, float, float]:
    """First sign change ``tau_s >= 0 -> < 0`` of the locked reaction along increasing SR.

    Returns
    -------
    (lower, upper, f_lower, f_upper)
        The bracketing speed ratios and the locked ``tau_s`` [N·m] there (all NaN if the
        reaction does not change sign below SR 1), the input of
        :meth:`ConverterTrimBatch.coupling_points
        <ptctrl.powertrain.converter_steady_state.ConverterTrimBatch.coupling_points>`.
    """
    keep = converged & (sr < 1.0) & np.isfinite(tau_s)
    order = np.argsort(sr[keep], kind="stable")
    s, f = sr[keep][order], tau_s[keep][order]
    for i in range(s.size - 1):
        if f[i] >= 0.0 > f[i + 1]:
            return s[i], s[i + 1], f[i], f[i + 1]
    return (math.nan,) * 4


@dataclass(frozen=True, eq=False)
class ConverterCharacteristic:
    """Steady-state characteristic of the converter at a fixed pump speed.

    Arrays have one entry per speed ratio (SI units throughout).

    Attributes
    ----------
    speed_ratio
        ``SR = w_t/w_p`` [-].
    pump_speed, turbine_speed
        ``w_p``, ``w_t`` [rad/s].
    torque_ratio
        ``TR = −τ_t/τ_p`` [-].
    capacity_factor
        ``K = w_p/√|τ_p|`` [rad/s/√(N·m)].
    efficiency
        Output/input power [-]: ``TR·SR`` for ``SR < 1``, ``1/(TR·SR)`` for ``SR > 1``.
    pump_torque, turbine_torque
        Shaft torques ``τ_p``, ``τ_t`` acting on the converter [N·m].
    stator_torque
        One-way clutch reaction ``τ_s`` on the stator [N·m] (0 when free).
    stator_speed
        ``w_s`` [rad/s] (0 when locked).
    flow
        Volumetric flow ``Q`` [m³/s] (< 0 in reverse flow).
    loss_power
        Power dissipated in the fluid, signal ``converter.P_loss`` [W].
    stator_mode
        ``"locked"`` or ``"free"``.
    coupling_point
        Speed ratio where the locked stator's reaction crosses zero (NaN if not below
        SR 0.975).
    stall_torque_ratio, stall_capacity_factor
        TR and K at SR = 0.
    peak_efficiency, peak_efficiency_speed_ratio
        Largest drive-range (SR < 1) efficiency of the grid and where it occurs.
    w_p
        Pump speed of the characteristic [rad/s].
    parameters
        Converter parameter values used, by path [SI].
    """

    speed_ratio: np.ndarray
    pump_speed: np.ndarray
    turbine_speed: np.ndarray
    torque_ratio: np.ndarray
    capacity_factor: np.ndarray
    efficiency: np.ndarray
    pump_torque: np.ndarray
    turbine_torque: np.ndarray
    stator_torque: np.ndarray
    stator_speed: np.ndarray
    flow: np.ndarray
    loss_power: np.ndarray
    stator_mode: np.ndarray
    coupling_point: float
    stall_torque_ratio: float
    stall_capacity_factor: float
    peak_efficiency: float
    peak_efficiency_speed_ratio: float
    w_p: float
    parameters: dict[str, float] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.speed_ratio.size)

    @property
    def reverse(self) -> np.ndarray:
        """(N,) True at overrun (reverse-flow) points, ``SR > 1``."""
        return self.speed_ratio > 1.0

    def to_dataframe(self) -> pd.DataFrame:
        """One row per speed ratio; columns named as the attributes (SI)."""
        import pandas as pd

        columns = (
            "speed_ratio",
            "torque_ratio",
            "capacity_factor",
            "efficiency",
            "pump_speed",
            "turbine_speed",
            "pump_torque",
            "turbine_torque",
            "stator_torque",
            "stator_speed",
            "flow",
            "loss_power",
            "stator_mode",
        )
        return pd.DataFrame({name: getattr(self, name) for name in columns})

    def to_json_dict(self) -> dict[str, Any]:
        """The characteristic as JSON-ready data (SI; NaN as ``null``)::

        {"speed_ratio": [...], "torque_ratio": [...], "capacity_factor": [...],
         "efficiency": [...], "stator_mode": [...], "coupling_point": x,
         "stall_torque_ratio": x, "stall_capacity_factor": x}
        """
        return {
            "speed_ratio": [_json_float(v) for v in self.speed_ratio],
            "torque_ratio": [_json_float(v) for v in self.torque_ratio],
            "capacity_factor": [_json_float(v) for v in self.capacity_factor],
            "efficiency": [_json_float(v) for v in self.efficiency],
            "stator_mode": [str(m) for m in self.stator_mode],
            "coupling_point": _json_float(self.coupling_point),
            "stall_torque_ratio": _json_float(self.stall_torque_ratio),
            "stall_capacity_factor": _json_float(self.stall_capacity_factor),
        }

    def summary(self) -> dict[str, float | None]:
        """Key figures: stall TR and K, coupling point, peak efficiency and where."""
        return {
            "w_p": self.w_p,
            "stall_torque_ratio": _json_float(self.stall_torque_ratio),
            "stall_capacity_factor": _json_float(self.stall_capacity_factor),
            "coupling_point": _json_float(self.coupling_point),
            "peak_efficiency": _json_float(self.peak_efficiency),
            "peak_efficiency_speed_ratio": _json_float(self.peak_efficiency_speed_ratio),
        }

    def plot(self) -> Figure:
        """Torque ratio, capacity factor, efficiency and stator state vs speed ratio.

        Thesis Figs. 3.4 (TR) and 3.5 (K), plus efficiency and Fig. 3.3's stator torque and
        speed. Drive points are drawn by stator mode, overrun points separately; the
        coupling point is marked. Uses the stored arrays only.
        """
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10.0, 7.5), layout="constrained")
        axes = fig.subplots(2, 2, sharex=True)
        sr = self.speed_ratio
        drive = sr < 1.0
        panels = (
            (axes[0, 0], self.torque_ratio, "torque ratio TR = −τ_t/τ_p [-]"),
            (axes[0, 1], self.capacity_factor, "capacity factor K = w_p/√|τ_p| [rad/s/√(N·m)]"),
            (axes[1, 0], self.efficiency, "efficiency η [-]"),
        )
        styles = {"locked": ("C0", "stator locked"), "free": ("C1", "stator free")}
        for ax, y, label in panels:
            for segment in (drive, ~drive):
                if np.any(segment):
                    ax.plot(sr[segment], y[segment], color="0.6", lw=1.0, zorder=1)
            for mode, (color, name) in styles.items():
                sel = self.stator_mode == mode
                ax.plot(sr[sel & drive], y[sel & drive], ".", color=color, ms=4, label=name)
                if np.any(sel & ~drive):
                    ax.plot(
                        sr[sel & ~drive],
                        y[sel & ~drive],
                        "x",
                        color=color,
                        ms=4,
                        label=f"{name}, reverse flow",
                    )
            if math.isfinite(self.coupling_point):
                ax.axvline(self.coupling_point, color="k", ls=":", lw=1.0, label="coupling point")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        ax = axes[1, 1]
        ax.plot(sr, self.stator_torque, ".-", color="C2", ms=3, label="stator torque τ_s [N·m]")
        ax.plot(sr, self.stator_speed, ".-", color="C3", ms=3, label="stator speed w_s [rad/s]")
        if math.isfinite(self.coupling_point):
            ax.axvline(self.coupling_point, color="k", ls=":", lw=1.0)
        ax.set_ylabel("stator")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        for ax in axes[1]:
            ax.set_xlabel("speed ratio SR = w_t/w_p [-]")
        cp = f"{self.coupling_point:.4f}" if math.isfinite(self.coupling_point) else "none"
        fig.suptitle(
            f"Converter characteristic at w_p = {self.w_p:g} rad/s: stall TR "
            f"{self.stall_torque_ratio:.3f}, stall K {self.stall_capacity_factor:.2f}, "
            f"coupling point SR {cp}, peak η {self.peak_efficiency:.3f}"
        )
        return fig


def characteristic_from_states(
    states: SteadyStates,
    cols: np.ndarray,
    *,
    coupling_point: float,
    stall: Mapping[str, float],
    w_p: float,
    parameters: Mapping[str, float],
) -> ConverterCharacteristic:
    """The characteristic of the columns ``cols`` of batched steady states.

    Parameters
    ----------
    states
        Batched steady states (:meth:`ConverterTrimBatch.solve
        <ptctrl.powertrain.converter_steady_state.ConverterTrimBatch.solve>`).
    cols
        Indices of the characteristic's columns, in speed-ratio order of the result.
    coupling_point, stall, w_p, parameters
        Coupling speed ratio, stall ``torque_ratio`` and ``capacity_factor``, pump speed
        [rad/s] and converter parameter values, stored as given.
    """
    v = {name: arr[cols] for name, arr in states.values.items()}
    sr = states.speed_ratio[cols]
    d = characteristic_quantities(v, sr)
    drive = np.flatnonzero((sr < 1.0) & np.isfinite(d["efficiency"]))
    if drive.size:
        i = drive[np.argmax(d["efficiency"][drive])]
        peak, peak_sr = float(d["efficiency"][i]), float(sr[i])
    else:
        peak = peak_sr = math.nan
    return ConverterCharacteristic(
        speed_ratio=sr,
        pump_speed=v["w_p"],
        turbine_speed=v["w_t"],
        torque_ratio=d["torque_ratio"],
        capacity_factor=d["capacity_factor"],
        efficiency=d["efficiency"],
        pump_torque=v["tau_p"],
        turbine_torque=v["tau_t"],
        stator_torque=v["tau_s"],
        stator_speed=v["w_s"],
        flow=v["Q"],
        loss_power=v["P_loss"],
        stator_mode=states.mode[cols].astype(str),
        coupling_point=float(coupling_point),
        stall_torque_ratio=float(stall["torque_ratio"]),
        stall_capacity_factor=float(stall["capacity_factor"]),
        peak_efficiency=peak,
        peak_efficiency_speed_ratio=peak_sr,
        w_p=float(w_p),
        parameters=dict(parameters),
    )


def converter_characteristic(
    params: Mapping[str, float] | None = None,
    speed_ratios: Sequence[float] | np.ndarray | None = None,
    *,
    w_p: float = 200.0,
    friction: str = "deur",
    reverse_angles: str = "physical",
    tol: float = 1e-9,
    max_iter: int = 50,
    retries: int = 2,
) -> ConverterCharacteristic:
    """Steady-state characteristic of the torque converter from the assembled plant.

    Parameters
    ----------
    params
        Parameter values by path (``{"converter.A": 0.0105}``, a
        :class:`~ptctrl.plant.parameters.ParameterSet`); defaults (Table 3.1) for the rest.
    speed_ratios
        Speed ratios ``w_t/w_p`` [-]; default :data:`DEFAULT_FORWARD_SPEED_RATIOS`
        (0..0.95) followed by :data:`DEFAULT_REVERSE_SPEED_RATIOS` (1.05..2.5).
    w_p
        Pump speed [rad/s] held at every point.
    friction, reverse_angles
        :class:`~ptctrl.plant.converter.TorqueConverter` options.
    tol
        Residual tolerance at ``w_p = 100 rad/s`` (scaled by ``(w_p/100)²``).
    max_iter
        Newton iterations per point.
    retries
        Batched retry passes seeded from converged neighbours.

    Returns
    -------
    ConverterCharacteristic

    Raises
    ------
    ParameterError
        A parameter that is unknown or out of its bounds (negative area, radius, inertia),
        named in the message.
    OperatingPointError
        A speed ratio below 0 or in :data:`UNSOLVABLE_BAND`, or points (named by their
        speed ratio) without a unique steady state after the retries.

    Examples
    --------
    >>> ch = converter_characteristic()
    >>> round(ch.stall_torque_ratio, 3), round(ch.coupling_point, 4)
    (2.021, 0.9091)
    """
    w_p = check_pump_speed(w_p)
    if speed_ratios is None:
        speed_ratios = np.concatenate([DEFAULT_FORWARD_SPEED_RATIOS, DEFAULT_REVERSE_SPEED_RATIOS])
    sr = check_speed_ratios(speed_ratios)
    batch = trim_batch(friction, reverse_angles, max_iter)
    p = batch.parameter_vector(params)
    # hidden columns: stall and the top of the drive range (brackets the coupling point)
    extra = np.array([0.0, UNSOLVABLE_BAND[0] - 1e-3])
    all_sr = np.concatenate([sr, extra])
    P = np.repeat(p[:, None], all_sr.size, axis=1)
    states = batch.solve(all_sr, np.full(all_sr.size, w_p), P, tol=tol, retries=retries)
    user = np.arange(sr.size)
    failed = user[~states.ok[user]]
    if failed.size:
        reasons = sorted({str(s) for s in states.status[failed]})
        raise OperatingPointError(
            f"no steady state at speed ratio(s) {format_values(sr[failed])} "
            f"({', '.join(reasons)}; w_p = {w_p:g} rad/s, after {retries} retries)"
        )
    stall_col = sr.size
    if not states.ok[stall_col]:
        raise OperatingPointError(
            f"no steady state at stall (speed ratio 0, w_p = {w_p:g} rad/s): "
            f"{states.status[stall_col]}"
        )
    stall = {
        k: float(v[0])
        for k, v in characteristic_quantities(
            {n: a[[stall_col]] for n, a in states.values.items()}, np.zeros(1)
        ).items()
    }
    lo, hi, f_lo, f_hi = coupling_bracket(
        all_sr, states.locked.values["tau_s"], states.locked.converged
    )
    coupling = batch.coupling_points(
        np.array([lo]),
        np.array([hi]),
        np.array([f_lo]),
        np.array([f_hi]),
        np.array([w_p]),
        p[:, None],
        tol=tol,
    )[0]
    return characteristic_from_states(
        states,
        user,
        coupling_point=coupling,
        stall=stall,
        w_p=w_p,
        parameters=batch.converter_values(p),
    )
