"""Offline dynamic-programming optimum of the gear and lock-up sequence over a drive cycle.

The cycle is cut into steps of ``dt`` (1 s). On the quasi-static model
(:class:`~ptctrl.mpc.quasi_static.QuasiStaticPowertrain`) every step has, for each of the
8 states ``(gear 1…4, lock-up open/engaged)``, a fuel mass (the steady fuel rate at the
step's mid speed and mean acceleration, times ``dt``; ``inf`` where the engine speed or
torque is out of bounds) and, the throttle being whatever the quasi-static point needs,
the throttle is not a decision left to optimise. Switching costs a fuel-equivalent
penalty per shift, per lock-up engagement or release, and a jerk proxy per rad/s of
turbine-speed change at a shift (the inertia torque of the shift is proportional to it).
A shift lands with the converter open (the lock-up re-engages a step later at the
earliest), as in the baseline. The Bellman recursion

``V_k(s⁻) = min_s [ c_switch(s⁻, s) + c_fuel,k(s) + V_{k+1}(s) ]``,  ``V_K ≡ 0``

over the previous state ``s⁻`` gives the exact optimum of that model in
``O(K · 8²)`` operations.

:class:`DpController` replays the optimal sequence on the nonlinear plant with the
baseline driver's pedals, so the optimum can be compared with the other controllers on
the same plant. The difference between the quasi-static fuel and the fuel of that
closed-loop replay is the error of the reduction (manifold and converter dynamics, the
inertia phase of the shifts, the driver's tracking error, the 1 s discretisation); the
study ``mpc-cycles`` reports it per cycle.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.controllers import Driver, DriverGains, EngineCalibration
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.cycles import DriveCycle
from ptctrl.errors import PtctrlError
from ptctrl.mpc.quasi_static import N_GEARS, QuasiStaticPowertrain
from ptctrl.plant.driveline import RoadLoad
from ptctrl.sim.closed_loop import Action

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "N_STATES",
    "DpController",
    "DpResult",
    "DpSettings",
    "bellman",
    "optimal_gears",
    "road_load",
    "sequence_fuel",
    "state_index",
    "transition_costs",
]

#: States of the recursion: (gear 1…4) × (lock-up open, engaged).
N_STATES = 2 * N_GEARS


def state_index(gear: np.ndarray | int, locked: np.ndarray | bool) -> np.ndarray:
    """State number ``2 (gear − 1) + locked`` of gear(s) 1…4 and lock-up flag(s)."""
    return 2 * (np.asarray(gear, int) - 1) + np.asarray(locked, int)


def _gear_of(state: np.ndarray) -> np.ndarray:
    return np.asarray(state) // 2 + 1


def _locked_of(state: np.ndarray) -> np.ndarray:
    return (np.asarray(state) % 2).astype(bool)


@dataclass(frozen=True)
class DpSettings:
    """Costs and rules of the gear-sequence optimisation.

    Attributes
    ----------
    dt
        Step length [s].
    shift_penalty_g
        Fuel-equivalent cost of one gear change [g].
    lockup_penalty_g
        Cost of one lock-up engagement or release [g].
    jerk_weight_g
        Cost per rad/s of turbine-speed change at a shift [g·s/rad] (jerk proxy).
    lockup_gears
        Gears in which the lock-up clutch may be engaged.
    max_gear_step
        Largest gear change in one step (3 allows 4 → 1 at a stop).
    torque_reserve
        Fraction of the full-load torque kept in reserve (quasi-static model) [1].
    """

    dt: float = 1.0
    shift_penalty_g: float = 0.3
    lockup_penalty_g: float = 0.15
    jerk_weight_g: float = 0.002
    lockup_gears: tuple[int, ...] = (2, 3, 4)
    max_gear_step: int = 3
    torque_reserve: float = 0.05

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def transition_costs(settings: DpSettings, turbine_speeds: np.ndarray) -> np.ndarray:
    """Switching costs ``(K, 8, 8)`` [g] from state ``s⁻`` (row) to ``s`` (column).

    Forbidden switches (a shift that lands locked, lock-up outside ``lockup_gears``,
    gear steps above ``max_gear_step``) cost ``inf``.

    Parameters
    ----------
    settings
        :class:`DpSettings`.
    turbine_speeds
        ``(K, 4)`` turbine speed [rad/s] of each gear at the start of each step.
    """
    w = np.asarray(turbine_speeds, float)
    s = np.arange(N_STATES)
    g, lk = _gear_of(s), _locked_of(s)
    g_from, g_to = g[:, None], g[None, :]
    shift = g_from != g_to
    base = np.where(shift, settings.shift_penalty_g, 0.0) + np.where(
        lk[:, None] != lk[None, :], settings.lockup_penalty_g, 0.0
    )
    forbidden = (shift & lk[None, :]) | (np.abs(g_from - g_to) > settings.max_gear_step)
    forbidden |= lk[None, :] & ~np.isin(g_to, settings.lockup_gears)
    base = np.where(forbidden, np.inf, base)
    dw = np.abs(w[:, g_from - 1] - w[:, g_to - 1])  # (K, 8, 8)
    return base[None] + settings.jerk_weight_g * dw


def bellman(
    stage: np.ndarray, transition: np.ndarray, initial: int
) -> tuple[np.ndarray, float, np.ndarray]:
    """Exact minimum of ``Σ_k transition[k, s_{k−1}, s_k] + stage[k, s_k]`` with
    ``s_{−1} = initial``.

    Parameters
    ----------
    stage
        ``(K, S)`` stage costs (``inf`` infeasible).
    transition
        ``(K, S, S)`` or ``(S, S)`` switching costs.
    initial
        State before the first step.

    Returns
    -------
    (path, cost, value)
        Optimal states ``(K,)``, the optimal cost, and the cost-to-go ``(K + 1, S)``
        indexed by the previous state.

    Raises
    ------
    PtctrlError
        No feasible sequence.
    """
    stage = np.asarray(stage, float)
    K, S = stage.shape
    trans = np.asarray(transition, float)
    if trans.ndim == 2:
        trans = np.broadcast_to(trans, (K, S, S))
    value = np.zeros((K + 1, S))
    policy = np.zeros((K, S), dtype=int)
    for k in range(K - 1, -1, -1):
        q = trans[k] + (stage[k] + value[k + 1])[None, :]
        policy[k] = np.argmin(q, axis=1)
        value[k] = q[np.arange(S), policy[k]]
    cost = float(value[0, initial])
    if not np.isfinite(cost):
        raise PtctrlError("dynamic programming: no feasible gear sequence")
    path = np.empty(K, dtype=int)
    s = initial
    for k in range(K):
        s = policy[k, s]
        path[k] = s
    return path, cost, value


@dataclass(frozen=True)
class DpResult:
    """Optimal gear and lock-up sequence of a cycle on the quasi-static model.

    Attributes
    ----------
    cycle
        Name of the cycle.
    time
        ``(K,)`` start of each step [s].
    gear, lockup
        ``(K,)`` gear (1…4) and lock-up engaged over each step.
    fuel_g
        ``(K,)`` quasi-static fuel of each step [g].
    cost
        Optimal cost (fuel plus penalties) [g].
    engine_speed, engine_torque, throttle
        ``(K,)`` quasi-static engine operating point [rad/s], [N·m], [1].
    settings
        The :class:`DpSettings` used.
    solve_time_s
        Wall time of the stage table and the recursion [s].
    """

    cycle: str
    time: np.ndarray
    gear: np.ndarray
    lockup: np.ndarray
    fuel_g: np.ndarray
    cost: float
    engine_speed: np.ndarray
    engine_torque: np.ndarray
    throttle: np.ndarray
    settings: DpSettings = field(default_factory=DpSettings)
    solve_time_s: float = 0.0

    @property
    def fuel_total_g(self) -> float:
        """Quasi-static fuel over the cycle [g]."""
        return float(np.sum(self.fuel_g))

    @property
    def shifts(self) -> int:
        """Gear changes (the initial first gear counts as given)."""
        return int(np.count_nonzero(np.diff(np.r_[1, self.gear])))

    @property
    def lockup_engagements(self) -> int:
        return int(np.count_nonzero(np.diff(np.r_[0, self.lockup.astype(int)]) > 0))

    def time_in_gear_s(self) -> dict[str, float]:
        dt = self.settings.dt
        return {str(g): float(dt * np.sum(self.gear == g)) for g in range(1, N_GEARS + 1)}

    def summary(self) -> dict[str, Any]:
        """Key figures (JSON-ready)."""
        return {
            "cycle": self.cycle,
            "fuel_g": self.fuel_total_g,
            "cost_g": self.cost,
            "shifts": self.shifts,
            "lockup_engagements": self.lockup_engagements,
            "lockup_time_s": float(self.settings.dt * np.sum(self.lockup)),
            "time_in_gear_s": self.time_in_gear_s(),
            "solve_time_s": self.solve_time_s,
            "settings": self.settings.to_dict(),
        }

    def to_dataframe(self) -> pd.DataFrame:
        import pandas as pd

        names = ("time", "gear", "lockup", "fuel_g", "engine_speed", "engine_torque", "throttle")
        return pd.DataFrame({n: getattr(self, n) for n in names})


def _trace(cycle: DriveCycle, dt: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, cycle.duration + 1e-9, dt)
    if t[-1] < cycle.duration - 1e-9:
        t = np.r_[t, cycle.duration]
    return t, np.asarray(cycle.speed_at(t), float)


def optimal_gears(
    cycle: DriveCycle,
    *,
    params: Mapping[str, float] | None = None,
    model: QuasiStaticPowertrain | None = None,
    settings: DpSettings | None = None,
    grade: float = 0.0,
) -> DpResult:
    """The optimal gear and lock-up sequence of ``cycle`` (module docstring).

    Parameters
    ----------
    cycle
        Drive cycle.
    params
        Parameter overrides (used to build the model when ``model`` is not given).
    model
        A quasi-static model (reuse its tabulated maps across cycles).
    settings
        :class:`DpSettings`.
    grade
        Road grade [rad].
    """
    settings = settings or DpSettings()
    model = model or QuasiStaticPowertrain(params, torque_reserve=settings.torque_reserve)
    t0 = time.perf_counter()
    t, v = _trace(cycle, settings.dt)
    op = model.stage_table(v, settings.dt, grade)
    K = t.size - 1
    stage = (op.fuel_rate * settings.dt * 1e3).reshape(K, N_STATES)
    gears = np.arange(1, N_GEARS + 1)
    w_t = model.turbine_speed(v[:-1, None], gears[None, :])
    trans = transition_costs(settings, w_t)
    path, cost, _ = bellman(stage, trans, int(state_index(1, False)))
    idx = np.arange(K)
    g, lk = _gear_of(path), _locked_of(path)

    def pick(a: np.ndarray) -> np.ndarray:
        return a[idx, g - 1, lk.astype(int)]

    return DpResult(
        cycle=cycle.name,
        time=t[:-1],
        gear=g,
        lockup=lk,
        fuel_g=stage[idx, path],
        cost=cost,
        engine_speed=pick(op.engine_speed),
        engine_torque=pick(op.engine_torque),
        throttle=pick(op.throttle),
        settings=settings,
        solve_time_s=time.perf_counter() - t0,
    )


def sequence_fuel(
    model: QuasiStaticPowertrain,
    cycle: DriveCycle,
    gears: np.ndarray,
    lockup: np.ndarray,
    dt: float = 1.0,
    grade: float = 0.0,
) -> np.ndarray:
    """Quasi-static fuel [g] of each step of ``cycle`` in the given gear and lock-up
    sequence (one entry per step; ``inf`` where infeasible)."""
    _, v = _trace(cycle, dt)
    v_mid = 0.5 * (v[1:] + v[:-1])
    op = model.operating_points(
        v_mid, np.diff(v) / dt, np.asarray(gears), np.asarray(lockup), grade
    )
    return op.fuel_rate * dt * 1e3


class DpController:
    """Replays a :class:`DpResult` on the plant; pedals from the baseline driver.

    Follows the :class:`~ptctrl.sim.Controller` protocol. The decision of step ``k`` is
    applied from ``time[k] − lead_s``. The lock-up is released ahead of a step that needs
    it open (a shift or an open step) by its release ramp, a shift waits until the
    clutch is open, and no engagement starts within ``shift_settle_s`` of a shift.

    Parameters
    ----------
    plan
        The DP optimum.
    cycle
        The same cycle (for the driver).
    mass, road_load
        Driver feed-forward (see :func:`ptctrl.powertrain.baseline_controller`).
    gains, calibration, lockup
        Driver tuning, ECU settings, lock-up command.
    lead_s
        How early each decision is applied [s].
    shift_settle_s
        Least time between a shift command and a lock-up engagement [s].
    """

    def __init__(
        self,
        plan: DpResult,
        cycle: DriveCycle,
        mass: float,
        road_load: tuple[float, float],
        *,
        gains: DriverGains | None = None,
        calibration: EngineCalibration | None = None,
        lockup: LockupCommand | None = None,
        lead_s: float = 0.0,
        shift_settle_s: float = 0.8,
    ) -> None:
        self.plan, self.cycle = plan, cycle
        self.driver = Driver(cycle, mass, road_load, gains or DriverGains())
        self.calibration = calibration or EngineCalibration()
        self.lockup = lockup or LockupCommand()
        self.lead_s, self.shift_settle_s = lead_s, shift_settle_s
        self.measurements: tuple[str, ...] = tuple(
            sorted({"vehicle.v", *EngineCalibration.measurements, *LockupCommand.measurements})
        )
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self.driver.reset()
        self.lockup.reset()
        self.gear, self._shift_t = 1, -1e9

    def _step_index(self, t: float) -> int:
        return int(
            np.clip(np.searchsorted(self.plan.time, t, "right") - 1, 0, self.plan.time.size - 1)
        )

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        throttle, brake = self.driver.pedals(t, float(y["vehicle.v"]))
        k = self._step_index(t + self.lead_s)
        target, engage = int(self.plan.gear[k]), bool(self.plan.lockup[k])
        ahead = self._step_index(t + self.lead_s + self.lockup.release_s)
        if ahead != k and (self.plan.gear[ahead] != target or not self.plan.lockup[ahead]):
            engage = False  # release in time for the next step
        if target != self.gear or t - self._shift_t < self.shift_settle_s:
            engage = False
        modes: dict[str, str] = {}
        capacity = self.lockup.command(t, engage, y, modes)
        if target != self.gear and not self.lockup.engaged:
            modes["gearbox.gear"] = str(target)
            modes["gearbox.phase"] = "slip_up" if target > self.gear else "slip_down"
            self.gear, self._shift_t = target, t
        inputs = {
            "brake.command": brake,
            **self.calibration.engine_inputs(throttle, y),
            "converter.lockup_capacity": capacity,
        }
        return Action(
            inputs, modes, {"gear": self.gear, "lockup": self.lockup.state, "fallbacks": {}}
        )


def road_load(params: Mapping[str, float]) -> tuple[float, tuple[float, float]]:
    """``(mass, (f0, f2))`` of the driver's feed-forward: the plant's
    :class:`~ptctrl.plant.driveline.RoadLoad` of the vehicle parameters."""
    road = RoadLoad.from_parameters(params)
    return road.m, (road.f0, road.f2)
