"""Result objects: batched steady states per stator mode and the converter characteristic."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.analysis.converter_characteristic.checks import _json_float
from ptctrl.analysis.converter_characteristic.plotting import plot_characteristic

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure


@dataclass(frozen=True, eq=False)
class ModeSolution:
    """Batched steady states of one stator mode.

    Attributes
    ----------
    mode
        ``"locked"`` or ``"free"``.
    converged
        (N,) residual below tolerance, on the flow branch of the speed ratio.
    residual
        (N,) largest absolute steady-state residual (``inf`` where never solved).
    values
        Signals by short name (``w_p, w_t, w_s, Q, tau_s, P_loss, tau_p, tau_t``), (N,).
    admissible_roots
        (N,) number of closed-form flow roots on the branch's side with ``w_s >= 0``
        (free mode; 2 flags a fold: the free steady state is not unique).
    """

    mode: str
    converged: np.ndarray
    residual: np.ndarray
    values: dict[str, np.ndarray]
    admissible_roots: np.ndarray


@dataclass(frozen=True, eq=False)
class SteadyStates:
    """Batched steady states with the stator mode chosen by the one-way clutch.

    Attributes
    ----------
    speed_ratio, w_p
        (N,) speed ratio and pump speed [rad/s] of each column.
    mode
        (N,) ``"locked"``, ``"free"`` or ``""`` (no valid steady state).
    status
        (N,) ``"ok"``, ``"no steady state"`` or ``"not unique"``.
    values
        Signals of the chosen mode by short name, (N,): NaN where ``mode == ""``; where
        the point is ``"not unique"``, the solution on the branch continued from lower
        speed ratios (the largest flow).
    locked, free
        The per-mode solutions.
    """

    speed_ratio: np.ndarray
    w_p: np.ndarray
    mode: np.ndarray
    status: np.ndarray
    values: dict[str, np.ndarray]
    locked: ModeSolution
    free: ModeSolution

    @property
    def ok(self) -> np.ndarray:
        """(N,) True where a unique valid steady state was found."""
        return self.status == "ok"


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
        return plot_characteristic(self)
