"""Offline dynamic-programming optimum of the gear and lock-up sequence over a drive cycle.

The cycle is cut into steps of ``dt`` (1 s). On the quasi-static model
(:class:`~ptctrl.mpc.quasi_static.QuasiStaticPowertrain`) every step has, for each of the
8 states ``(gear 1…4, lock-up open/engaged)``, a fuel mass (the steady fuel rate at the
step's mid speed and mean acceleration, times ``dt``; ``inf`` where the engine speed or
torque is out of bounds) and, the throttle being whatever the quasi-static point needs,
the throttle is not a decision left to optimise. Switching costs a fuel-equivalent
penalty per shift, per lock-up engagement or release, and a jerk proxy per rad/s of
turbine-speed change at a shift (the inertia torque of the shift is proportional to it).
The drivability constraint set (:class:`~ptctrl.controllers.drivability.DrivabilityConstraints`,
the one the run-time :class:`~ptctrl.controllers.shift_guard.ShiftGuard` enforces) bounds
both: a locked state below the gear's least locked engine speed is infeasible (the
quasi-static model), an upshift that lands the turbine below ``w_upshift_min`` or a
downshift above ``w_downshift_max`` is forbidden, and no shift follows another within
``min_dwell_s`` (steps of ``dt`` at least the dwell apart need no extra state; shorter
steps carry the steps since the last shift). A shift lands with the converter open (the
lock-up re-engages a step later at the earliest), as in the baseline.

A trace may ask more than the car can give (a launch beyond its acceleration, a steep
grade). Such a stage has no feasible state; rather than having no solution, it is
**saturated** (:func:`stage_costs`): every state whose only fault is the car's limit costs
its full-load fuel plus :data:`SATURATION_PENALTY_G` and a cost per unit of shortfall
(relative torque and speed excess), so the recursion picks the state with the most
tractive effort — a low gear, converter open — and the stage is marked infeasible
(:attr:`DpResult.infeasible`). The Bellman recursion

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

import functools
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.controllers import Driver, DriverGains, EngineCalibration
from ptctrl.controllers.drivability import DrivabilityConstraints
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.cycles import DriveCycle
from ptctrl.errors import PtctrlError
from ptctrl.mpc.quasi_static import N_GEARS, OperatingPoints, QuasiStaticPowertrain
from ptctrl.plant.driveline import RoadLoad
from ptctrl.powertrain import default_parameters
from ptctrl.sim.closed_loop import Action

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "N_STATES",
    "SATURATION_PENALTY_G",
    "SHORTFALL_WEIGHT_G",
    "DpController",
    "DpResult",
    "DpSettings",
    "bellman",
    "optimal_gears",
    "road_load",
    "sequence_fuel",
    "stage_costs",
    "state_index",
    "transition_costs",
]

#: States of the recursion: (gear 1…4) × (lock-up open, engaged).
N_STATES = 2 * N_GEARS

#: Cost of a saturated (infeasible) stage [g]: far above any stage's fuel and any sum of
#: switching penalties, so that a feasible state always wins where one exists.
SATURATION_PENALTY_G = 1.0e4

#: Cost per unit of shortfall of a saturated stage [g] (a 10 % torque excess costs 100 g
#: more than the state that the car can nearly give).
SHORTFALL_WEIGHT_G = 1.0e3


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


def transition_costs(
    settings: DpSettings,
    turbine_speeds: np.ndarray,
    constraints: DrivabilityConstraints | None = None,
) -> np.ndarray:
    """Switching costs ``(K, 8, 8)`` [g] from state ``s⁻`` (row) to ``s`` (column).

    Forbidden switches (a shift that lands locked, lock-up outside ``lockup_gears``,
    gear steps above ``max_gear_step``, and by ``constraints`` an upshift landing the
    turbine below ``w_upshift_min`` or a downshift landing it above ``w_downshift_max``)
    cost ``inf``. Staying in the gear is never forbidden, so a sequence always exists.

    Parameters
    ----------
    settings
        :class:`DpSettings`.
    turbine_speeds
        ``(K, 4)`` turbine speed [rad/s] of each gear at the start of each step.
    constraints
        Drivability constraint set (default:
        :meth:`~ptctrl.controllers.drivability.DrivabilityConstraints.default`).
    """
    c = constraints or DrivabilityConstraints.default()
    w = np.asarray(turbine_speeds, float)
    base = _switching_base(settings)
    w_to = w[:, _G_TO - 1]  # (K, 8, 8) turbine speed the shift lands at
    dw = np.abs(w[:, _G_FROM - 1] - w_to)
    speed_bad = (_UPSHIFT & (w_to < c.w_upshift_min)) | (_DOWNSHIFT & (w_to > c.w_downshift_max))
    return np.where(speed_bad, np.inf, base + settings.jerk_weight_g * dw)


#: Gear of the previous (row) and the next (column) state of a switch, and its direction.
_G_FROM = (np.arange(N_STATES) // 2 + 1)[:, None] + np.zeros((1, N_STATES), int)
_G_TO = _G_FROM.T.copy()
_UPSHIFT, _DOWNSHIFT = _G_TO > _G_FROM, _G_TO < _G_FROM


@functools.lru_cache(maxsize=16)
def _switching_base(settings: DpSettings) -> np.ndarray:
    """``(8, 8)`` switching costs without the speed-dependent terms [g] (``inf``:
    forbidden by ``settings``); computed once per settings (the planner's hot path)."""
    s = np.arange(N_STATES)
    g, lk = _gear_of(s), _locked_of(s)
    g_from, g_to = g[:, None], g[None, :]
    shift = g_from != g_to
    base = np.where(shift, settings.shift_penalty_g, 0.0) + np.where(
        lk[:, None] != lk[None, :], settings.lockup_penalty_g, 0.0
    )
    forbidden = (shift & lk[None, :]) | (np.abs(g_from - g_to) > settings.max_gear_step)
    forbidden |= lk[None, :] & ~np.isin(g_to, settings.lockup_gears)
    out = np.where(forbidden, np.inf, base)
    out.setflags(write=False)
    return out


def stage_costs(
    model: QuasiStaticPowertrain, op: OperatingPoints, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage costs ``(K, 8)`` [g] of a stage table, saturated where a stage asks more
    than the car can give (module docstring).

    Parameters
    ----------
    model
        The quasi-static model of ``op`` (its engine map and limiter).
    op
        :meth:`~ptctrl.mpc.quasi_static.QuasiStaticPowertrain.stage_table` of the trace,
        shape ``(K, 4, 2)``.
    dt
        Step length [s].

    Returns
    -------
    (cost, fuel, infeasible)
        ``(K, 8)`` each: the costs (fuel of feasible states; full-load fuel plus
        :data:`SATURATION_PENALTY_G` plus :data:`SHORTFALL_WEIGHT_G` per unit of shortfall
        for states beyond the car's limits; ``inf`` for states a rule excludes), the fuel
        [g] (at full load beyond the limits) and the mask of the states beyond the limits.
    """
    K = op.fuel_rate.shape[0]
    fuel = (op.fuel_rate * dt * 1e3).reshape(K, N_STATES)
    short = op.shortfall.reshape(K, N_STATES)
    beyond = np.isfinite(short) & (short > 0.0)
    w = np.minimum(op.engine_speed, model.w_max).reshape(K, N_STATES)
    full = model.engine.fuel_rate(w, op.engine_torque.reshape(K, N_STATES)) * dt * 1e3
    saturated = full + SATURATION_PENALTY_G + SHORTFALL_WEIGHT_G * np.where(beyond, short, 0.0)
    return np.where(beyond, saturated, fuel), np.where(beyond, full, fuel), beyond


def dwell_steps(constraints: DrivabilityConstraints, dt: float) -> int:
    """Least number of ``dt`` steps between two shifts that keeps ``min_dwell_s``."""
    return max(1, int(np.ceil(constraints.min_dwell_s / dt - 1e-9)))


def dwell_transitions(trans: np.ndarray, n_dwell: int) -> np.ndarray:
    """``(K, S·n, S·n)`` transitions over (state, steps since the last shift, capped at
    ``n − 1``): a shift only from the capped count, and it resets the count to 0
    (``n = n_dwell``; ``n_dwell = 1``: ``trans`` unchanged)."""
    if n_dwell <= 1:
        return trans
    K, S, _ = trans.shape
    n = n_dwell
    s = np.arange(S)
    shift = (_gear_of(s)[:, None] != _gear_of(s)[None, :])[None]
    out = np.full((K, n * S, n * S), np.inf)
    for c in range(n):
        rows = slice(c * S, (c + 1) * S)
        nxt = min(c + 1, n - 1)
        out[:, rows, nxt * S : (nxt + 1) * S] = np.where(shift, np.inf, trans)
        if c == n - 1:
            out[:, rows, 0:S] = np.where(shift, trans, np.inf)
    return out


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
        No finite-cost sequence. The planners' stage costs (:func:`stage_costs`) are
        finite for every state the car's limits alone exclude and staying in a gear is
        never forbidden, so they never raise; a generic problem may.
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
    infeasible
        ``(K,)`` steps the trace asks more than the car can give: saturated to the state
        of least shortfall (:func:`stage_costs`; its ``fuel_g`` is at full load).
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
    infeasible: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    @property
    def infeasible_time_s(self) -> float:
        """Time of the saturated steps [s]."""
        return float(self.settings.dt * np.count_nonzero(self.infeasible))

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
            "infeasible_time_s": self.infeasible_time_s,
            "settings": self.settings.to_dict(),
        }

    def to_dataframe(self) -> pd.DataFrame:
        import pandas as pd

        names = ("time", "gear", "lockup", "fuel_g", "engine_speed", "engine_torque", "throttle")
        frame = pd.DataFrame({n: getattr(self, n) for n in names})
        if self.infeasible.size == frame.shape[0]:
            frame["infeasible"] = self.infeasible
        return frame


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
    initial_gear: int = 1,
) -> DpResult:
    """The optimal gear and lock-up sequence of ``cycle`` (module docstring).

    Parameters
    ----------
    cycle
        Drive cycle.
    params
        Parameter overrides (used to build the model when ``model`` is not given).
    model
        A quasi-static model (reuse its tabulated maps across cycles); its drivability
        constraint set (``model.constraints``) bounds the states and the shifts.
    settings
        :class:`DpSettings`.
    grade
        Road grade [rad].
    initial_gear
        Gear before the first step (converter open).
    """
    settings = settings or DpSettings()
    model = model or QuasiStaticPowertrain(params, torque_reserve=settings.torque_reserve)
    t0 = time.perf_counter()
    t, v = _trace(cycle, settings.dt)
    op = model.stage_table(v, settings.dt, grade)
    K = t.size - 1
    stage, fuel, beyond = stage_costs(model, op, settings.dt)
    gears = np.arange(1, N_GEARS + 1)
    w_t = model.turbine_speed(v[:-1, None], gears[None, :])
    trans = transition_costs(settings, w_t, model.constraints)
    n_dwell = dwell_steps(model.constraints, settings.dt)
    aug = dwell_transitions(trans, n_dwell)
    start = int(state_index(initial_gear, False)) + (n_dwell - 1) * N_STATES
    path, cost, _ = bellman(np.tile(stage, (1, n_dwell)), aug, start)
    path = path % N_STATES
    idx = np.arange(K)
    g, lk = _gear_of(path), _locked_of(path)

    def pick(a: np.ndarray) -> np.ndarray:
        return a[idx, g - 1, lk.astype(int)]

    return DpResult(
        cycle=cycle.name,
        time=t[:-1],
        gear=g,
        lockup=lk,
        fuel_g=fuel[idx, path],
        cost=cost,
        engine_speed=pick(op.engine_speed),
        engine_torque=pick(op.engine_torque),
        throttle=pick(op.throttle),
        settings=settings,
        solve_time_s=time.perf_counter() - t0,
        infeasible=beyond[idx, path],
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
    applied from ``time[k] − lead_s``. Every shift and every lock-up engagement goes
    through the :class:`~ptctrl.controllers.shift_guard.ShiftGuard` (dwell, reversal,
    shift rate, engine speed after the shift, lock-up only in an engaged gear above its
    floor), so a replay the plant does not follow exactly (a delayed shift) keeps the
    drivability constraints too. The lock-up is released ahead of a step that needs it
    open (a shift or an open step) by its release ramp, and a shift waits until the
    clutch is open.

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
    guard
        The run-time gate of the shifts and the lock-up (default: the shipped constraint
        set on the default car, :meth:`ShiftGuard.from_parameters` of
        :func:`~ptctrl.powertrain.default_parameters`).
    initial_gear
        Gear the plant starts in (:meth:`reset` returns to it).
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
        guard: ShiftGuard | None = None,
        initial_gear: int = 1,
    ) -> None:
        self.plan, self.cycle = plan, cycle
        self.driver = Driver(cycle, mass, road_load, gains or DriverGains())
        self.calibration = calibration or EngineCalibration()
        self.lockup = lockup or LockupCommand()
        self.lead_s = lead_s
        self.guard = guard or ShiftGuard.from_parameters(default_parameters())
        self.initial_gear = int(initial_gear)
        self.measurements: tuple[str, ...] = tuple(
            sorted({"vehicle.v", *EngineCalibration.measurements, *LockupCommand.measurements})
        )
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self.driver.reset()
        self.lockup.reset()
        self.guard.reset(self.initial_gear)
        self.gear = self.initial_gear

    def _step_index(self, t: float) -> int:
        return int(
            np.clip(np.searchsorted(self.plan.time, t, "right") - 1, 0, self.plan.time.size - 1)
        )

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        v = float(y["vehicle.v"])
        throttle, brake = self.driver.pedals(t, v)
        k = self._step_index(t + self.lead_s)
        request, engage = int(self.plan.gear[k]), bool(self.plan.lockup[k])
        ahead = self._step_index(t + self.lead_s + self.lockup.release_s)
        if ahead != k and (self.plan.gear[ahead] != request or not self.plan.lockup[ahead]):
            engage = False  # release in time for the next step
        target = self.guard.permit(t, v, request)
        shifting = request != self.gear
        engage = engage and self.guard.lockup_allowed(t, v, self.lockup.engaged, shifting)
        modes: dict[str, str] = {}
        capacity = self.lockup.command(t, engage, y, modes)
        if target != self.gear and not self.lockup.engaged:
            modes["gearbox.gear"] = str(target)
            modes["gearbox.phase"] = "slip_up" if target > self.gear else "slip_down"
            self.guard.record(t, target)
            self.gear = target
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
