"""Shift MPC: gear (1–4), lock-up and throttle chosen jointly over a preview of the cycle.

The integer decision is solved **exactly** over the admissible sequences — every gear and
lock-up sequence over the preview with at most ``max_shifts`` gear changes (default two:
over a 30 s preview a launch needs two upshifts, and with one the planner holds a low
gear it would leave within the preview; on UDDS that cost 3 % fuel) — by one of two
methods:

``"quasi-static"`` (default)
    The quasi-static model (:class:`~ptctrl.mpc.quasi_static.QuasiStaticPowertrain`, the
    same as the offline DP's) evaluates all 8 states over ``horizon_s`` seconds of preview
    in 1 s stages (the first from the measured speed), and a recursion over (state,
    shifts used) — equivalent to enumerating the admissible sequences, but linear in the
    horizon — returns the cheapest: fuel, the DP's shift, lock-up and jerk-proxy
    penalties, engine speed within idle … limiter, torque within the full-load curve and
    the drivability constraint set (the gear's least locked engine speed, the engine speed
    after a shift) as constraints; a stage asking more than the car can give is saturated
    to the state of most tractive effort, as in the DP (:func:`~ptctrl.mpc.dp.stage_costs`).
    The throttle and brake then come from one warm-started real-time iteration of the
    throttle-MPC problem (:mod:`ptctrl.mpc.transcription`, :mod:`ptctrl.mpc.solvers`,
    solved by the
    :class:`~ptctrl.mpc.receding_horizon.RecedingHorizon` the throttle MPC uses too) with
    the planned gears as its stage parameters, or from the baseline driver
    (``throttle="driver"``).
``"nlp"``
    The throttle-MPC problem itself is solved (one RTI step, warm-started from the
    shifted previous solution) for each gear sequence of its 2 s horizon with at most one
    shift (stay, or ±1 gear now or at mid-horizon, kinematically admissible ones only);
    the candidate with the least NLP cost plus shift penalty wins, and its solution sets
    the pedals (no second solve) when the gear it assumed is applied. The lock-up follows
    the quasi-static plan.

``ptctrl study run mpc-cycles`` measures both (solve time, fuel, tracking). Failures never
crash the run: a failed solve applies the previous plan shifted by one sample, then the
baseline driver's pedals; a gear plan that fails (an error, not an over-demanding trace:
that is saturated) falls back to the Table 3.3 schedule; each is counted in
``Action.info["fallbacks"]``. Every gear request — the plan's, the ``"nlp"`` method's,
the fallback schedule's, a replayed DP optimum's — and every lock-up engagement passes
the :class:`~ptctrl.controllers.shift_guard.ShiftGuard` of the drivability constraint set
(dwell, reversal, shift rate, engine speed after the shift, lock-up only in an engaged
gear above its floor). The lock-up clutch is engaged by slip control on the converter
model (:class:`~ptctrl.controllers.lockup.LockupCommand` with the quasi-static model's
converter characteristic).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ptctrl.controllers import Driver, DriverGains, EngineCalibration, ShiftSchedule
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.cycles import DriveCycle
from ptctrl.errors import PtctrlError
from ptctrl.mpc.control_model import gear_parameters
from ptctrl.mpc.distance_tracking import DistanceTracking
from ptctrl.mpc.dp import (
    N_STATES,
    DpResult,
    DpSettings,
    bellman,
    road_load,
    stage_costs,
    state_index,
    transition_costs,
)
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.quasi_static import N_GEARS, QuasiStaticPowertrain, cached_model
from ptctrl.mpc.receding_horizon import RecedingHorizon
from ptctrl.mpc.solvers import SolveResult
from ptctrl.sim.closed_loop import Action

__all__ = [
    "WEIGHTS",
    "GearPlan",
    "PreviewCosts",
    "ShiftMpc",
    "ShiftMpcSettings",
    "plan_gears",
]

#: Below this reference speed [m/s] (now and a second ahead) the car is held by the driver.
HOLD_SPEED = 0.01

#: Throttle-MPC weights of the shift MPC (the rest as :class:`~ptctrl.mpc.problem.Weights`).
#: Fuel counts four times more than in the throttle MPC; the speed error as much, since a
#: fair comparison is at equal tracking: with a speed weight of 1.5 the car ran 0.2 km/h
#: below the trace on average (UDDS 0–300 s: 0.46 % short of the distance, against 0.05 %
#: for the production baseline) and part of the "saving" was driving less. With speed 4 and
#: fuel 8 it tracks closer than the production baseline on the four standard cycles (RMS
#: 0.14–0.26 vs 0.16–0.47 km/h, distance within 0.1 % of the baseline's); fuel 8 rather
#: than 5 saved 0.1–0.2 % more on each (UDDS 626.2 vs 627.6 g). A dearer brake pedal and
#: pedal rate keep the real-time iteration from planning brake against throttle (the
#: pedals applied are exclusive anyway, :func:`~ptctrl.mpc.receding_horizon.exclusive_pedals`).
WEIGHTS: dict[str, float] = {
    "fuel": 8.0,
    "speed": 4.0,
    "terminal_speed": 4.0,
    "brake": 8.0,
    "throttle_rate": 1.0,
    "jerk": 0.05,
}


@dataclass(frozen=True)
class ShiftMpcSettings:
    """Settings of the shift MPC.

    Attributes
    ----------
    horizon_s
        Preview of the quasi-static gear plan [s] (in ``costs.dt`` stages).
    max_shifts
        Most gear changes in one planned sequence.
    gear_method
        ``"quasi-static"`` or ``"nlp"`` (module docstring).
    throttle
        ``"mpc"`` (throttle-MPC problem with the planned gears) or ``"driver"``.
    costs
        Penalties and rules shared with the offline DP (:class:`~ptctrl.mpc.dp.DpSettings`).
    nlp_shift_stages
        Stages of the throttle-MPC horizon at which the ``"nlp"`` method tries a shift.
    distance_time_constant_s
        Time constant of the position feedback on the throttle MPC's speed reference
        [s] (:class:`~ptctrl.mpc.distance_tracking.DistanceTracking`); ``0``: none.
    distance_offset_max
        Largest shift of the speed reference by that feedback [m/s].
    """

    horizon_s: float = 30.0
    max_shifts: int = 2
    gear_method: str = "quasi-static"
    throttle: str = "mpc"
    costs: DpSettings = field(default_factory=DpSettings)
    nlp_shift_stages: tuple[int, ...] = (0, 10)
    distance_time_constant_s: float = 0.0
    distance_offset_max: float = 0.5


@dataclass(frozen=True)
class GearPlan:
    """An optimal admissible sequence over the preview.

    Attributes
    ----------
    gear, lockup
        ``(H,)`` gear and lock-up of each stage (stage 0 starts now).
    cost
        Its cost (fuel + penalties) [g].
    infeasible
        ``(H,)`` stages saturated: the preview asks more than the car can give there.
    """

    gear: np.ndarray
    lockup: np.ndarray
    cost: float
    infeasible: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))


def _augmented_transitions(trans: np.ndarray, max_shifts: int) -> np.ndarray:
    """``(K, S·(m+1), S·(m+1))`` transitions over (state, shifts used): a gear change
    moves to the next shift count, sequences beyond ``max_shifts`` are infeasible."""
    K = trans.shape[0]
    m = max_shifts + 1
    s = np.arange(N_STATES)
    shift = (s[:, None] // 2) != (s[None, :] // 2)
    out = np.full((K, m * N_STATES, m * N_STATES), np.inf)
    for n in range(m):
        rows = slice(n * N_STATES, (n + 1) * N_STATES)
        same = np.where(shift, np.inf, trans)
        out[:, rows, rows] = same
        if n + 1 < m:
            cols = slice((n + 1) * N_STATES, (n + 2) * N_STATES)
            out[:, rows, cols] = np.where(shift, trans, np.inf)
    return out


def plan_gears(
    model: QuasiStaticPowertrain,
    speeds: np.ndarray,
    gear: int,
    locked: bool,
    costs: DpSettings,
    *,
    max_shifts: int = 2,
    shift_now: bool = True,
    grade: float = 0.0,
    stages: tuple[np.ndarray, np.ndarray] | None = None,
) -> GearPlan:
    """Cheapest admissible gear and lock-up sequence over a preview (exact).

    The states and shifts obey the model's drivability constraint set
    (``model.constraints``); a stage beyond the car's limits is saturated
    (:func:`~ptctrl.mpc.dp.stage_costs`), so a plan always exists.

    Parameters
    ----------
    model
        Quasi-static model.
    speeds
        ``(H + 1,)`` speeds [m/s] at the stage boundaries, ``costs.dt`` apart (the first
        the measured one).
    gear, locked
        Current gear and lock-up state.
    costs
        Penalties and rules (:class:`~ptctrl.mpc.dp.DpSettings`).
    max_shifts
        Most gear changes in the sequence.
    shift_now
        Whether stage 0 may change gear (not during the dwell after a shift).
    grade
        Road grade [rad].
    stages
        The stage costs and the saturation mask of ``speeds`` (``(H, 8)`` each, as
        :func:`~ptctrl.mpc.dp.stage_costs` gives them), if already known
        (:class:`PreviewCosts`).
    """
    v = np.asarray(speeds, float)
    if stages is None:
        stage, _, beyond = stage_costs(model, model.stage_table(v, costs.dt, grade), costs.dt)
    else:
        stage, beyond = stages
    w_t = model.turbine_speed(v[:-1, None], np.arange(1, N_GEARS + 1)[None, :])
    trans = transition_costs(costs, w_t, model.constraints)
    if not shift_now:
        s = np.arange(N_STATES)
        trans[0] = np.where((s[:, None] // 2) != (s[None, :] // 2), np.inf, trans[0])
    aug = _augmented_transitions(trans, max_shifts)
    stage_aug = np.tile(stage, (1, max_shifts + 1))
    path, cost, _ = bellman(stage_aug, aug, int(state_index(gear, locked)))
    states = path % N_STATES
    infeasible = beyond[np.arange(states.size), states]
    return GearPlan(states // 2 + 1, (states % 2).astype(bool), cost, infeasible)


class PreviewCosts:
    """Stage costs of the gear plan's preview, each stage of the trace computed once.

    Stage ``k ≥ 1`` of the preview at time ``t`` runs between two points of the trace,
    ``t + k·dt`` and ``t + (k + 1)·dt``, and is the same stage for every sample that sees
    it; only stage 0 starts from the measured speed. The rows are kept by their start time,
    so a sample evaluates the quasi-static model on stage 0 and the stage that entered the
    preview (2 rows instead of ``H``, the same numbers as :func:`plan_gears` computes from
    the speeds).

    Parameters
    ----------
    model
        Quasi-static model.
    dt
        Stage length [s].
    grade
        Road grade [rad] (constant).
    """

    def __init__(self, model: QuasiStaticPowertrain, dt: float, grade: float = 0.0) -> None:
        self.model, self.dt, self.grade = model, float(dt), float(grade)
        self.rows: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def reset(self) -> None:
        self.rows.clear()

    def set_grade(self, grade: float, tolerance: float = 2e-3) -> None:
        """Preview on ``grade`` [rad] from now on. The cached rows are dropped only when
        the grade moved by more than ``tolerance`` [rad] from the one they were computed
        on: an estimate moves a little every sample, and recomputing every row each time
        would cost the preview its cache for nothing the gear choice can see."""
        if abs(float(grade) - self.grade) > tolerance:
            self.rows.clear()
            self.grade = float(grade)

    def __call__(self, t: float, speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(cost, infeasible)``, ``(H, 8)`` each, of the preview at ``t`` [s] over
        ``speeds`` (``(H + 1,)`` [m/s], the first the measured one, then the trace at
        ``t + k·dt``)."""
        v = np.asarray(speeds, float)
        H = v.size - 1
        keys = [round((t + self.dt * k) * 1e6) for k in range(H)]  # start times [µs]
        new = [k for k in range(1, H) if keys[k] not in self.rows]
        rows = np.array([0, *new])
        op = self.model.step_table(v[rows], v[rows + 1], self.dt, self.grade)
        cost, _, beyond = stage_costs(self.model, op, self.dt)
        for j, k in enumerate(new, start=1):
            self.rows[keys[k]] = (cost[j], beyond[j])
        if len(self.rows) > 40 * H:  # forget the stages the preview has left (at 0.1 s
            # samples 10 start times per second are live: prune every few seconds)
            self.rows = {key: r for key, r in self.rows.items() if key >= keys[0]}
        out_cost, out_beyond = np.empty((H, N_STATES)), np.empty((H, N_STATES), bool)
        out_cost[0], out_beyond[0] = cost[0], beyond[0]
        for k in range(1, H):
            out_cost[k], out_beyond[k] = self.rows[keys[k]]
        return out_cost, out_beyond


class ShiftMpc:
    """Controller (:class:`~ptctrl.sim.Controller` protocol) running the shift MPC.

    Parameters
    ----------
    cycle
        Reference trace (previewed).
    settings
        :class:`ShiftMpcSettings`.
    problem
        Throttle-MPC problem (horizon, weights, solver); ``sample_time`` must equal the
        closed-loop period (default: :data:`WEIGHTS` on the throttle MPC's defaults).
    params
        Plant parameter values by path (models take the same values).
    grade
        Road grade [rad] (constant), previewed.
    model
        Quasi-static model (default: :func:`~ptctrl.mpc.quasi_static.cached_model` of
        ``params``, built once per process).
    calibration, driver_gains, lockup
        ECU, the fallback driver's gains, the lock-up command (default: slip control
        with the quasi-static model's converter characteristic).
    replay
        A DP optimum whose gears and lock-up are replayed instead of planned (the throttle
        MPC then runs on the optimal gears: a like-for-like reference for the planner).
    guard
        The run-time gate of every shift and lock-up engagement (default:
        :meth:`ShiftGuard.from_parameters` of ``params`` with the quasi-static model's
        constraint set).
    initial_gear
        Gear the plant starts in (:meth:`reset` returns to it).

    Attributes
    ----------
    receding_horizon
        The :class:`~ptctrl.mpc.receding_horizon.RecedingHorizon` solving the throttle-MPC
        problem (its variants, plan and solve observers).
    gear_plan
        The last :class:`GearPlan` (``None`` after a gear fallback).
    """

    def __init__(
        self,
        cycle: DriveCycle,
        settings: ShiftMpcSettings | None = None,
        problem: MpcProblem | None = None,
        *,
        params: Mapping[str, float] | None = None,
        grade: float = 0.0,
        model: QuasiStaticPowertrain | None = None,
        calibration: EngineCalibration | None = None,
        driver_gains: DriverGains | None = None,
        lockup: LockupCommand | None = None,
        replay: DpResult | None = None,
        guard: ShiftGuard | None = None,
        initial_gear: int = 1,
    ) -> None:
        from ptctrl.powertrain import default_parameters

        self.cycle = cycle
        self.settings = settings or ShiftMpcSettings()
        if self.settings.gear_method not in ("quasi-static", "nlp"):
            raise PtctrlError(f"shift MPC: unknown gear_method '{self.settings.gear_method}'")
        if self.settings.throttle not in ("mpc", "driver"):
            raise PtctrlError(f"shift MPC: unknown throttle source '{self.settings.throttle}'")
        self.problem = problem or MpcProblem().with_weights(**WEIGHTS)
        self._params = dict(default_parameters(overrides=dict(params or {})))
        self.grade = float(grade)
        self.qs = model or cached_model(
            self._params, torque_reserve=self.settings.costs.torque_reserve
        )
        self.calibration = calibration or EngineCalibration()
        mass, road = road_load(self._params)
        self.driver = Driver(cycle, mass, road, driver_gains or DriverGains())
        self.schedule = ShiftSchedule()
        self.lockup = lockup or LockupCommand(converter=self.qs.converter)
        self.replay = replay
        self.guard = guard or ShiftGuard.from_parameters(self._params, self.qs.constraints)
        self.preview = PreviewCosts(self.qs, self.settings.costs.dt, self.grade)
        self.initial_gear = int(initial_gear)
        self.distance = (
            DistanceTracking(
                self.settings.distance_time_constant_s, self.settings.distance_offset_max
            )
            if self.settings.distance_time_constant_s > 0.0
            else None
        )
        self._gears = [gear_parameters(self._params, g) for g in range(1, N_GEARS + 1)]
        self.receding_horizon = RecedingHorizon(self._params, self.problem)
        if self.settings.throttle == "mpc" or self.settings.gear_method == "nlp":
            self.receding_horizon.variant("open")  # compile now, not in the loop
            self.receding_horizon.variant("locked")
        self.reset(0.0)

    # -- Controller protocol ----------------------------------------------------------
    @property
    def measurements(self) -> tuple[str, ...]:
        names = {"vehicle.v", "engine.T_m", *EngineCalibration.measurements}
        names.update(LockupCommand.measurements)
        for v in self.receding_horizon.variants.values():
            names.update(v.estimator.measurements)
        return tuple(sorted(names))

    @property
    def fallbacks(self) -> dict[str, int]:
        """Fallbacks since the last reset: ``plan`` (previous plan shifted), ``driver``
        (the baseline driver's pedals) and ``gear`` (the schedule's gear, no plan)."""
        return {**self.receding_horizon.fallbacks, "gear": self._gear_fallbacks}

    def reset(self, t0: float) -> None:
        self.driver.reset()
        self.schedule.reset(self.initial_gear)
        self.lockup.reset()
        self.guard.reset(self.initial_gear)
        self.preview.reset()
        if self.distance is not None:
            self.distance.reset()
        self.gear = self.initial_gear
        self.receding_horizon.reset()
        self._gear_fallbacks = 0
        self.gear_plan: GearPlan | None = None
        self._nlp_best: tuple[str, int, SolveResult, np.ndarray] | None = None

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        t0 = time.perf_counter()
        v = float(y["vehicle.v"])
        info: dict[str, Any] = {}
        if self.distance is not None:
            info["distance_error_m"] = self.distance.update(t, v, float(self.cycle.speed_at(t)))
        driver_pedals = self.driver.pedals(t, v)
        self.schedule.update(t, v)  # kept current for the gear fallback
        request, engage = self._plan_gears(t, v, info)
        holding = (
            float(self.cycle.speed_at(t)) < HOLD_SPEED
            and float(self.cycle.speed_at(t + 1.0)) < HOLD_SPEED
            and v < 0.5
        )
        if self.settings.gear_method == "nlp" and not holding:
            request = self._nlp_gear(t, y, info)
        # every gear request and lock-up engagement passes the one gate
        target = self.guard.permit(t, v, request)
        if target != request:
            info["guard_blocked"] = request
        shifting = request != self.gear
        engage = engage and self.guard.lockup_allowed(t, v, self.lockup.engaged, shifting)
        modes: dict[str, str] = {}
        capacity = self.lockup.command(t, engage, y, modes)
        if target != self.gear and not self.lockup.engaged:
            modes["gearbox.gear"] = str(target)
            modes["gearbox.phase"] = "slip_up" if target > self.gear else "slip_down"
            self.guard.record(t, target)
            self.gear = target
        if holding:
            throttle, brake = driver_pedals
            self.receding_horizon.plan = None
            info["mode"] = "hold"
        elif self.settings.throttle == "driver":
            throttle, brake = driver_pedals
            info["mode"] = "driver"
        else:
            throttle, brake = self._throttle(t, y, info, driver_pedals)
        self.receding_horizon.remember(np.array([throttle, brake]), v)
        inputs = {
            "brake.command": float(brake),
            **self.calibration.engine_inputs(float(throttle), y),
            "converter.lockup_capacity": capacity,
        }
        info.update(gear=self.gear, lockup=self.lockup.state, fallbacks=dict(self.fallbacks))
        info["solve_time_s"] = time.perf_counter() - t0
        return Action(inputs, modes, info)

    def set_grade_estimate(self, grade: float) -> None:
        """Road grade [rad] to preview from now on (an estimator's, e.g.
        :class:`~ptctrl.mpc.sensor_feedback.SensorFeedback`'s): the throttle MPC's stages take
        it at once, the gear plan's preview within :meth:`PreviewCosts.set_grade`'s
        tolerance."""
        self.grade = float(grade)
        self.preview.set_grade(self.grade)

    # -- gear plan --------------------------------------------------------------------
    def _plan_gears(self, t: float, v: float, info: dict[str, Any]) -> tuple[int, bool]:
        st = self.settings
        dt = st.costs.dt
        n = max(1, round(st.horizon_s / dt))
        speeds = np.asarray(self.cycle.speed_at(t + dt * np.arange(n + 1)), float)
        speeds[0] = max(v, 0.0)
        locked = self.lockup.state in ("engaging", "locked")  # an engagement is a commitment
        if self.replay is not None:
            r = self.replay
            k = np.clip(np.searchsorted(r.time, t + dt * np.arange(n), "right") - 1, 0, None)
            self.gear_plan = GearPlan(r.gear[k], r.lockup[k], float("nan"))
            return int(r.gear[k[0]]), bool(r.lockup[k[0]])
        try:
            plan = plan_gears(
                self.qs,
                speeds,
                self.gear,
                locked,
                st.costs,
                max_shifts=st.max_shifts,
                shift_now=self.guard.may_shift(t),
                grade=self.grade,
                stages=self.preview(t, speeds),
            )
        except PtctrlError:
            self._gear_fallbacks += 1
            info["gear_fallback"] = True
            self.gear_plan = None
            return self.schedule.gear, False
        self.gear_plan = plan
        if plan.infeasible.size and plan.infeasible[0]:
            info["infeasible"] = True  # saturated: the trace asks more than the car gives
        info["gear_plan"] = plan.gear.tolist()
        info["lockup_plan"] = plan.lockup.astype(int).tolist()
        return int(plan.gear[0]), bool(plan.lockup[0])

    def _nlp_gear(self, t: float, y: Mapping[str, float], info: dict[str, Any]) -> int:
        """Least-cost admissible gear sequence of the throttle-MPC horizon (one RTI step
        per candidate from the same warm start). The winner's solution is kept for the
        pedals: :meth:`_throttle` applies it when the lock-up variant and the stage-0 gear
        it assumed are the ones applied (a shift may wait for the lock-up to open)."""
        self._nlp_best = None
        if not self.guard.may_shift(t):
            return self.gear
        rh = self.receding_horizon
        name = "locked" if self.lockup.state == "locked" else "open"
        var = rh.variant(name)
        tr, N = var.tr, self.problem.horizon
        X0 = rh.initial_state(name, y)
        v_ref = self._v_ref(t, N)
        v = float(y["vehicle.v"])
        candidates: list[tuple[int, int | None]] = [(self.gear, None)]
        for g in (self.gear - 1, self.gear + 1):
            for stage in self.settings.nlp_shift_stages:
                if not (1 <= g <= N_GEARS and stage < N):
                    continue
                w = self.qs.turbine_speed(v_ref[stage:], g)
                w_min = self.qs.lockup_min_speed[g - 1]
                lands = (
                    self.guard.permit(t, v, g) == g
                    if stage == 0
                    else self.guard.speed_allows(float(v_ref[stage]), g)
                )
                if (
                    lands
                    and np.all(w <= self.qs.w_max)
                    and (self.lockup.state != "locked" or np.all(w >= w_min))
                ):
                    candidates.append((g, stage))
        best, best_cost, t0 = self.gear, np.inf, time.perf_counter()
        for g, k in candidates:
            gears = np.full(N + 1, self.gear)
            if k is not None:
                gears[k:] = g
            P = self._stage_parameters(y, gears, v_ref)
            res = rh.solve(name, X0, P, repeats=1)
            if not res.success:
                continue
            p = tr.parameters(X0, P)
            _, U = tr.unpack(res.w)
            w = tr.pack(tr.rollout(X0, U, P), U)
            cost = getattr(var.solver, "stage_cost", var.solver.cost)(w, p)
            cost += (
                0.0
                if k is None
                else self.settings.costs.shift_penalty_g * self.problem.weights.fuel
            )
            if cost < best_cost:
                best, best_cost = (g if k == 0 else self.gear), cost
                self._nlp_best = (name, int(gears[0]), res, P)
        info["nlp_candidates"] = len(candidates)
        info["nlp_time_s"] = time.perf_counter() - t0
        return best

    # -- throttle MPC -----------------------------------------------------------------
    def _v_ref(self, t: float, N: int) -> np.ndarray:
        v_ref = np.asarray(self.cycle.speed_at(t + self.problem.sample_time * np.arange(N + 1)))
        return v_ref if self.distance is None else self.distance.reference(v_ref)

    def _stage_parameters(
        self, y: Mapping[str, float], gears: np.ndarray, v_ref: np.ndarray
    ) -> np.ndarray:
        T_m = float(y["engine.T_m"])
        return np.array(
            [
                [*self._gears[int(g) - 1], self.grade, T_m, v]
                for g, v in zip(gears, v_ref, strict=True)
            ]
        )

    def _planned_stage_gears(self, N: int) -> np.ndarray:
        """Gear per throttle-MPC stage from the quasi-static plan."""
        gears = np.full(N + 1, self.gear)
        plan = self.gear_plan
        if plan is not None:
            k = np.minimum(
                (self.problem.sample_time * np.arange(N + 1) / self.settings.costs.dt).astype(int),
                plan.gear.size - 1,
            )
            gears[1:] = plan.gear[k[1:]]
        return gears

    def _throttle(
        self,
        t: float,
        y: Mapping[str, float],
        info: dict[str, Any],
        driver_pedals: tuple[float, float],
    ) -> tuple[float, float]:
        rh = self.receding_horizon
        name = "locked" if self.lockup.state == "locked" else "open"
        best = self._nlp_best
        if best is not None and best[:2] == (name, self.gear):  # the nlp winner, as applied
            _, _, res, P = best
            info.update(mode="mpc", variant=name, success=res.success, status=res.status)
            return rh.apply(t, name, res, P, driver_pedals, info)
        N = self.problem.horizon
        X0 = rh.initial_state(name, y)
        P = self._stage_parameters(y, self._planned_stage_gears(N), self._v_ref(t, N))
        res = rh.solve(name, X0, P)
        info.update(mode="mpc", variant=name, success=res.success, status=res.status)
        info["mpc_solve_time_s"] = res.solve_time_s
        return rh.apply(t, name, res, P, driver_pedals, info)
