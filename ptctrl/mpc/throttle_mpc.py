"""Throttle MPC: throttle and brake for speed tracking with minimal fuel and jerk.

Gears come from the Table 3.3 schedule and the lock-up clutch from its schedule, exactly
as in the rule-based baseline; spark (MBT) and Φ from the baseline's
:class:`~ptctrl.controllers.EngineCalibration`. Over the horizon the MPC previews the
drive cycle (reference speed per stage) and the gears the schedule will select on it.

Failures never crash the run: if the solver fails (or returns a non-finite or
out-of-bounds plan), the controller applies the previous plan shifted by one sample;
if there is none left, the baseline driver's pedals. Both are counted in ``Action.info``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ptctrl.controllers import Driver, DriverGains, EngineCalibration, LockupSchedule, ShiftSchedule
from ptctrl.cycles import DriveCycle
from ptctrl.mpc.control_model import ControlModel, build_control_model, gear_parameters
from ptctrl.mpc.estimation import FullStateFeedback, StateEstimator
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.solvers import MpcSolver, SolveResult, make_solver
from ptctrl.mpc.transcription import Transcription, transcribe
from ptctrl.plant.driveline import RoadLoad
from ptctrl.sim.closed_loop import Action

__all__ = ["ThrottleMpc", "predicted_gears"]

#: Standstill: below this reference speed [m/s] (now and a second ahead) the car is held.
HOLD_SPEED = 0.01


def predicted_gears(schedule: ShiftSchedule, gear: int, speeds: np.ndarray) -> np.ndarray:
    """Gears the schedule would select along the speed sequence ``speeds`` [m/s] from
    ``gear`` (thresholds and hysteresis; the dwell time is ignored)."""
    out = np.empty(len(speeds), dtype=int)
    up, hyst = schedule.upshift_kmh, schedule.hysteresis_kmh
    for k, v in enumerate(np.asarray(speeds) * 3.6):
        if gear <= len(up) and v > up[gear - 1]:
            gear += 1
        elif gear > 1 and v < up[gear - 2] - hyst:
            gear -= 1
        out[k] = gear
    return out


@dataclass
class _Variant:
    model: ControlModel
    tr: Transcription
    solver: MpcSolver
    estimator: StateEstimator


@dataclass
class ThrottleMpc:
    """Controller (:class:`~ptctrl.sim.Controller` protocol) running the throttle MPC.

    Parameters
    ----------
    cycle
        Reference speed trace (previewed over the horizon).
    problem
        :class:`~ptctrl.mpc.problem.MpcProblem`; its ``sample_time`` must equal the
        closed-loop period.
    params
        Plant parameter values by path (the control model takes the same values).
    grade
        Road grade [rad] (a constant or a function of time), previewed.
    shift, lockup, calibration
        Gear schedule, lock-up schedule (``None``: always open) and the ECU.
    estimator
        ``model -> StateEstimator`` (default full-state feedback).
    driver_gains
        Gains of the baseline driver used as the last fallback.
    """

    cycle: DriveCycle
    problem: MpcProblem = field(default_factory=MpcProblem)
    params: Mapping[str, float] | None = None
    grade: float | Callable[[float], float] = 0.0
    shift: ShiftSchedule = field(default_factory=ShiftSchedule)
    lockup: LockupSchedule | None = field(default_factory=LockupSchedule)
    calibration: EngineCalibration = field(default_factory=EngineCalibration)
    estimator: Callable[[ControlModel], StateEstimator] = FullStateFeedback
    driver_gains: DriverGains = field(default_factory=DriverGains)

    def __post_init__(self) -> None:
        from ptctrl.powertrain import default_parameters

        self._params = dict(default_parameters(overrides=dict(self.params or {})))
        road = RoadLoad.from_parameters(self._params)
        self.driver = Driver(self.cycle, road.m, (road.f0, road.f2), self.driver_gains)
        self._variants: dict[str, _Variant] = {}
        self._variant("open")  # compile the open-converter problem now, not in the loop
        self.reset(0.0)

    # -- Controller protocol ----------------------------------------------------------
    @property
    def measurements(self) -> tuple[str, ...]:
        names = {"vehicle.v", "engine.T_m", *EngineCalibration.measurements}
        for v in ("open", "locked"):
            names.update(self._variant(v).estimator.measurements)
        return tuple(sorted(names))

    def reset(self, t0: float) -> None:
        self.driver.reset()
        self.shift.reset(1)
        if self.lockup is not None:
            self.lockup.reset()
        for v in self._variants.values():
            v.estimator.reset()
        self._shift_t = -1e9
        self._plan: tuple[str, np.ndarray, np.ndarray, float] | None = None  # variant, w, lam, t
        self._u_prev = np.zeros(2)
        self._v_prev: float | None = None
        self.fallbacks = {"plan": 0, "driver": 0}
        self.solves = 0

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        v = float(y["vehicle.v"])
        modes = self._schedules(t, v)
        locked = self.lockup is not None and self.lockup.engaged
        driver_pedals = self.driver.pedals(t, v)
        info: dict[str, Any] = {"gear": self.shift.gear, "lockup": locked}
        v_ref_now = float(self.cycle.speed_at(t))
        v_ref_next = float(self.cycle.speed_at(t + 1.0))
        if v_ref_now < HOLD_SPEED and v_ref_next < HOLD_SPEED and v < 0.5:
            throttle, brake = driver_pedals  # hold the car at rest: no optimisation
            self._plan = None
            info["mode"] = "hold"
        else:
            throttle, brake = self._mpc(t, y, "locked" if locked else "open", info, driver_pedals)
        u = np.array([throttle, brake])
        self._u_prev, self._v_prev = u, v
        inputs = {
            "brake.command": float(brake),
            **self.calibration.engine_inputs(float(throttle), y),
        }
        if self.lockup is not None:
            inputs["converter.lockup_capacity"] = self.lockup.capacity if locked else 0.0
        else:
            inputs["converter.lockup_capacity"] = 0.0
        info["fallbacks"] = dict(self.fallbacks)
        return Action(inputs, modes, info)

    # -- internals --------------------------------------------------------------------
    def _variant(self, name: str) -> _Variant:
        if name not in self._variants:
            model = build_control_model(self._params, name)
            tr = transcribe(model, self.problem)
            self._variants[name] = _Variant(model, tr, make_solver(tr), self.estimator(model))
        return self._variants[name]

    def _schedules(self, t: float, v: float) -> dict[str, str]:
        modes: dict[str, str] = {}
        previous = self.shift.gear
        gear = self.shift.update(t, v)
        if gear is not None:
            modes["gearbox.gear"] = str(gear)
            modes["gearbox.phase"] = "slip_up" if gear > previous else "slip_down"
            self._shift_t = t
        if self.lockup is not None:
            engage = self.lockup.update(v, self.shift.gear, shifting=t - self._shift_t < 1.0)
            if engage is not None:
                modes["converter.lockup"] = "slip_forward" if engage else "open"
        return modes

    def _grade(self, t: float) -> float:
        return float(self.grade(t)) if callable(self.grade) else float(self.grade)

    def _stage_parameters(self, t: float, y: Mapping[str, float], tr: Transcription) -> np.ndarray:
        N, dt = tr.N, self.problem.sample_time
        times = t + dt * np.arange(N + 1)
        v_ref = np.asarray(self.cycle.speed_at(times), float)
        gears = predicted_gears(self.shift, self.shift.gear, v_ref)
        gears[0] = self.shift.gear
        P = np.empty((N + 1, tr.nP))
        T_m = float(y["engine.T_m"])
        for k in range(N + 1):
            ratio, eff = gear_parameters(self._params, int(gears[k]))
            P[k] = [ratio, eff, self._grade(times[k]), T_m, v_ref[k]]
        return P

    def _initial_guess(
        self, variant: str, X0: np.ndarray, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Shifted previous controls (or the last input held), states simulated from the
        measured state: the linearisation point is always a model trajectory."""
        tr = self._variants[variant].tr
        if self._plan is not None and self._plan[0] == variant:
            _, w_prev, lam, _ = self._plan
            _, U = tr.unpack(w_prev)
            U = np.vstack([U[1:], U[-1:]])
            lam = np.concatenate([lam[tr.nX + tr.nh :], lam[-(tr.nX + tr.nh) :]])
        else:
            U = np.tile(np.concatenate([self._u_prev, [0.0, 0.0]]), (tr.N, 1))
            lam = None
        return tr.pack(tr.rollout(X0, U, P), U), lam

    def _mpc(
        self,
        t: float,
        y: Mapping[str, float],
        variant: str,
        info: dict[str, Any],
        driver_pedals: tuple[float, float],
    ) -> tuple[float, float]:
        var = self._variant(variant)
        tr = var.tr
        x = var.estimator.estimate(y)
        v_prev = float(y["vehicle.v"]) if self._v_prev is None else self._v_prev
        X0 = tr.augment(x, self._u_prev, v_prev)
        P = self._stage_parameters(t, y, tr)
        p = tr.parameters(X0, P)
        cold = self._plan is None or self._plan[0] != variant
        w0, lam0 = self._initial_guess(variant, X0, P)
        res = self._solve(var.solver, w0, p, lam0, repeats=3 if cold else 1, tr=tr, X0=X0, P=P)
        self.solves += 1
        info.update(
            mode="mpc",
            variant=variant,
            solver=var.solver.name,
            success=res.success,
            status=res.status,
            iterations=res.iterations,
            solve_time_s=res.solve_time_s,
            cost=res.cost,
        )
        X, U = tr.unpack(res.w)
        lbU, ubU = tr.lbU[:2], tr.ubU[:2]
        ok: bool | np.bool_ = res.success and np.all(np.isfinite(res.w))
        ok = ok and bool(np.all(U[0, :2] >= lbU - 1e-6) and np.all(U[0, :2] <= ubU + 1e-6))
        if ok:
            self._plan = (
                variant,
                res.w,
                res.lam_g if res.lam_g is not None else np.zeros(len(tr.lbg)),
                t,
            )
            info["fallback"] = None
            u0 = np.clip(U[0, :2], lbU, ubU)
            dt = self.problem.sample_time
            info["prediction"] = {
                "t": (t + dt * np.arange(tr.N + 1)).tolist(),
                "v": X[:, tr.model.speed_index].tolist(),
                "throttle": U[:, 0].tolist(),
                "brake": U[:, 1].tolist(),
            }
            var.estimator.predict(u0, P[0, :4])
            return float(u0[0]), float(u0[1])
        # fallback 1: the previous plan, shifted by the samples since it was made
        if self._plan is not None and self._plan[0] == variant:
            _, w_prev, _, t_plan = self._plan
            k = round((t - t_plan) / self.problem.sample_time)
            if 0 < k < tr.N:
                _, U_prev = tr.unpack(w_prev)
                self.fallbacks["plan"] += 1
                info["fallback"] = "plan"
                u0 = np.clip(U_prev[k, :2], lbU, ubU)
                var.estimator.predict(u0, P[0, :4])
                return float(u0[0]), float(u0[1])
        # fallback 2: the baseline driver
        self._plan = None
        self.fallbacks["driver"] += 1
        info["fallback"] = "driver"
        var.estimator.predict(np.array(driver_pedals), P[0, :4])
        return driver_pedals

    @staticmethod
    def _solve(
        solver: MpcSolver,
        w0: np.ndarray,
        p: np.ndarray,
        lam0: np.ndarray | None,
        repeats: int,
        tr: Transcription,
        X0: np.ndarray,
        P: np.ndarray,
    ) -> SolveResult:
        """``repeats`` solves, each from the model trajectory of the last controls."""
        res = solver.solve(w0, p, lam0)
        elapsed = res.solve_time_s
        for _ in range(repeats - 1):
            if not res.success:
                break
            _, U = tr.unpack(res.w)
            res = solver.solve(tr.pack(tr.rollout(X0, U, P), U), p, res.lam_g)
            elapsed += res.solve_time_s
        return SolveResult(
            res.w, res.cost, res.success, res.status, res.iterations, elapsed, res.lam_g
        )

