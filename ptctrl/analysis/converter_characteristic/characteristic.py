"""The converter's steady-state characteristic at a fixed pump speed.

:func:`converter_characteristic` trims every speed ratio in one batched call per stator
mode (:mod:`~ptctrl.analysis.converter_characteristic.trim`), lets the one-way clutch
choose the mode, refines the coupling point and derives torque ratio, capacity factor and
efficiency.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ptctrl.analysis.converter_characteristic.checks import (
    _check_pump_speed,
    _check_speed_ratios,
    _fmt_list,
)
from ptctrl.analysis.converter_characteristic.constants import (
    CONVERTER,
    DEFAULT_FORWARD_SPEED_RATIOS,
    DEFAULT_REVERSE_SPEED_RATIOS,
    UNSOLVABLE_BAND,
)
from ptctrl.analysis.converter_characteristic.results import (
    ConverterCharacteristic,
    SteadyStates,
)
from ptctrl.analysis.converter_characteristic.trim import ConverterTrimBatch, trim_batch
from ptctrl.errors import OperatingPointError


def _derived(values: Mapping[str, np.ndarray], speed_ratio: np.ndarray) -> dict[str, np.ndarray]:
    """Torque ratio, capacity factor and efficiency from the signals (NaN-safe)."""
    tau_p, tau_t, w_p = values["tau_p"], values["tau_t"], values["w_p"]
    with np.errstate(all="ignore"):
        tr = -tau_t / tau_p
        k = w_p / np.sqrt(np.abs(tau_p))
        eta = np.where(speed_ratio < 1.0, tr * speed_ratio, 1.0 / (tr * speed_ratio))
    return {"torque_ratio": tr, "capacity_factor": k, "efficiency": eta}


def _brackets(
    sr: np.ndarray, tau_s: np.ndarray, converged: np.ndarray
) -> tuple[float, float, float, float]:
    """First sign change ``tau_s >= 0 -> < 0`` of the locked reaction along increasing SR."""
    keep = converged & (sr < 1.0) & np.isfinite(tau_s)
    order = np.argsort(sr[keep], kind="stable")
    s, f = sr[keep][order], tau_s[keep][order]
    for i in range(s.size - 1):
        if f[i] >= 0.0 > f[i + 1]:
            return s[i], s[i + 1], f[i], f[i + 1]
    return (math.nan,) * 4


def _characteristic_from(
    states: SteadyStates,
    cols: np.ndarray,
    *,
    coupling_point: float,
    stall: Mapping[str, float],
    w_p: float,
    parameters: Mapping[str, float],
) -> ConverterCharacteristic:
    v = {name: arr[cols] for name, arr in states.values.items()}
    sr = states.speed_ratio[cols]
    d = _derived(v, sr)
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


def _converter_values(batch: ConverterTrimBatch, p: np.ndarray) -> dict[str, float]:
    prefix = f"{CONVERTER}."
    return {n: float(v) for n, v in zip(batch.p_names, p, strict=True) if n.startswith(prefix)}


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
    w_p = _check_pump_speed(w_p)
    if speed_ratios is None:
        speed_ratios = np.concatenate([DEFAULT_FORWARD_SPEED_RATIOS, DEFAULT_REVERSE_SPEED_RATIOS])
    sr = _check_speed_ratios(speed_ratios)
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
            f"no steady state at speed ratio(s) {_fmt_list(sr[failed])} "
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
        for k, v in _derived(
            {n: a[[stall_col]] for n, a in states.values.items()}, np.zeros(1)
        ).items()
    }
    lo, hi, f_lo, f_hi = _brackets(all_sr, states.locked.values["tau_s"], states.locked.converged)
    coupling = batch.coupling_points(
        np.array([lo]),
        np.array([hi]),
        np.array([f_lo]),
        np.array([f_hi]),
        np.array([w_p]),
        p[:, None],
        tol=tol,
    )[0]
    return _characteristic_from(
        states,
        user,
        coupling_point=coupling,
        stall=stall,
        w_p=w_p,
        parameters=_converter_values(batch, p),
    )
