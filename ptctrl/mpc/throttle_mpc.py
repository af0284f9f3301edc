"""Throttle MPC: throttle and brake for speed tracking with minimal fuel and jerk.

Gears come from the Table 3.3 schedule and the lock-up clutch from its schedule, exactly
as in the rule-based baseline: their requests pass the drivability constraint set's
:class:`~ptctrl.controllers.shift_guard.ShiftGuard` and the clutch closes by slip control
(:class:`~ptctrl.controllers.shift_schedule.GuardedSchedules`, the thesis baseline's);
spark (MBT) and Φ from the baseline's :class:`~ptctrl.controllers.EngineCalibration`.
Over the horizon the MPC previews the drive cycle (reference speed per stage) and the
gears the schedule will select on it.

The problem is solved by :class:`~ptctrl.mpc.receding_horizon.RecedingHorizon` (shared
with the shift MPC). Failures never crash the run: if the solver fails (or returns a
non-finite or out-of-bounds plan), the controller applies the previous plan shifted by
one sample; if there is none left, the baseline driver's pedals. Both are counted in
``Action.info``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ptctrl.controllers import Driver, DriverGains, EngineCalibration, LockupSchedule, ShiftSchedule
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.controllers.shift_schedule import GuardedSchedules
from ptctrl.cycles import DriveCycle
from ptctrl.mpc.control_model import ControlModel, gear_parameters
from ptctrl.mpc.estimation import FullStateFeedback, StateEstimator
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.receding_horizon import RecedingHorizon
from ptctrl.mpc.transcription import Transcription
from ptctrl.plant.driveline import RoadLoad
from ptctrl.sim.closed_loop import Action
from ptctrl.units import m_s_to_kmh

__all__ = ["ThrottleMpc", "predicted_gears"]

#: Standstill: below this reference speed [m/s] (now and a second ahead) the car is held.
HOLD_SPEED = 0.01


def predicted_gears(schedule: ShiftSchedule, gear: int, speeds: np.ndarray) -> np.ndarray:
    """Gears the schedule would select along the speed sequence ``speeds`` [m/s] from
    ``gear`` (thresholds and hysteresis; the dwell time is ignored)."""
    out = np.empty(len(speeds), dtype=int)
    up, hyst = schedule.upshift_kmh, schedule.hysteresis_kmh
    for k, v_m_s in enumerate(np.asarray(speeds, float)):
        v = m_s_to_kmh(float(v_m_s))
        if gear <= len(up) and v > up[gear - 1]:
            gear += 1
        elif gear > 1 and v < up[gear - 2] - hyst:
            gear -= 1
        out[k] = gear
    return out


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
    guard
        The drivability gate of the schedules' requests (default:
        :meth:`ShiftGuard.from_parameters` of the parameters).
    initial_gear
        Gear the plant starts in (:meth:`reset` returns to it).
    estimator
        ``model -> StateEstimator`` (default full-state feedback).
    driver_gains
        Gains of the baseline driver used as the last fallback.

    Attributes
    ----------
    receding_horizon
        The :class:`~ptctrl.mpc.receding_horizon.RecedingHorizon` solving the problem
        (its variants, plan and solve observers).
    solves
        Solves since the last reset.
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
    guard: ShiftGuard | None = None
    initial_gear: int = 1

    def __post_init__(self) -> None:
        from ptctrl.powertrain import default_parameters

        self._params = dict(default_parameters(overrides=dict(self.params or {})))
        road = RoadLoad.from_parameters(self._params)
        self.driver = Driver(self.cycle, road.m, (road.f0, road.f2), self.driver_gains)
        if self.guard is None:
            self.guard = ShiftGuard.from_parameters(self._params)
        self.schedules = GuardedSchedules(self.shift, self.lockup, self.guard, LockupCommand())
        self.receding_horizon = RecedingHorizon(self._params, self.problem, self.estimator)
        # compile the open-converter problem now, not in the loop
        self.receding_horizon.variant("open")
        self.reset(0.0)

    # -- Controller protocol ----------------------------------------------------------
    @property
    def measurements(self) -> tuple[str, ...]:
        names = {"vehicle.v", "engine.T_m", *EngineCalibration.measurements}
        names.update(LockupCommand.measurements)
        for v in ("open", "locked"):
            names.update(self.receding_horizon.variant(v).estimator.measurements)
        return tuple(sorted(names))

    @property
    def fallbacks(self) -> dict[str, int]:
        """Fallbacks since the last reset: ``plan`` (previous plan shifted), ``driver``."""
        return self.receding_horizon.fallbacks

    def reset(self, t0: float) -> None:
        self.driver.reset()
        self.schedules.reset(self.initial_gear)
        self.receding_horizon.reset()
        self.solves = 0

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        v = float(y["vehicle.v"])
        modes, capacity = self.schedules.step(t, v, y)
        locked = self.schedules.command.state == "locked"  # the control model's variant
        driver_pedals = self.driver.pedals(t, v)
        info: dict[str, Any] = {"gear": self.schedules.gear, "lockup": locked}
        v_ref_now = float(self.cycle.speed_at(t))
        v_ref_next = float(self.cycle.speed_at(t + 1.0))
        if v_ref_now < HOLD_SPEED and v_ref_next < HOLD_SPEED and v < 0.5:
            throttle, brake = driver_pedals  # hold the car at rest: no optimisation
            self.receding_horizon.plan = None
            info["mode"] = "hold"
        else:
            throttle, brake = self._mpc(t, y, "locked" if locked else "open", info, driver_pedals)
        self.receding_horizon.remember(np.array([throttle, brake]), v)
        inputs = {
            "brake.command": float(brake),
            **self.calibration.engine_inputs(float(throttle), y),
            "converter.lockup_capacity": capacity,
        }
        info["fallbacks"] = dict(self.fallbacks)
        return Action(inputs, modes, info)

    def set_grade_estimate(self, grade: float) -> None:
        """Road grade [rad] to preview from now on, constant over the horizon (an
        estimator's, e.g. :class:`~ptctrl.mpc.sensor_feedback.SensorFeedback`'s); it replaces
        the :attr:`grade` given at construction."""
        self.grade = float(grade)

    # -- internals --------------------------------------------------------------------
    def _grade(self, t: float) -> float:
        return float(self.grade(t)) if callable(self.grade) else float(self.grade)

    def _stage_parameters(self, t: float, y: Mapping[str, float], tr: Transcription) -> np.ndarray:
        N, dt = tr.N, self.problem.sample_time
        times = t + dt * np.arange(N + 1)
        v_ref = np.asarray(self.cycle.speed_at(times), float)
        gears = predicted_gears(self.shift, self.schedules.gear, v_ref)
        gears[0] = self.schedules.gear
        P = np.empty((N + 1, tr.nP))
        T_m = float(y["engine.T_m"])
        for k in range(N + 1):
            ratio, eff = gear_parameters(self._params, int(gears[k]))
            P[k] = [ratio, eff, self._grade(times[k]), T_m, v_ref[k]]
        return P

    def _mpc(
        self,
        t: float,
        y: Mapping[str, float],
        variant: str,
        info: dict[str, Any],
        driver_pedals: tuple[float, float],
    ) -> tuple[float, float]:
        rh = self.receding_horizon
        var = rh.variant(variant)
        X0 = rh.initial_state(variant, y)
        P = self._stage_parameters(t, y, var.tr)
        res = rh.solve(variant, X0, P)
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
        return rh.apply(t, variant, res, P, driver_pedals, info)
