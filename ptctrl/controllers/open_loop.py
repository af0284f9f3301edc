"""Pedal profiles with the automatic shift schedule: the controller of the launch,
lock-up and engine-braking studies."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from ptctrl.controllers.baseline import EngineCalibration
from ptctrl.controllers.shift_schedule import LockupSchedule, ShiftSchedule
from ptctrl.sim.closed_loop import Action

__all__ = ["PedalProfile"]


def _zero(_t: float) -> float:
    return 0.0


@dataclass
class PedalProfile:
    """Throttle and brake as functions of time; gears from the shift schedule.

    Attributes
    ----------
    throttle, brake
        Pedal positions in [0, 1] as functions of time [s].
    shift
        Shift schedule (``None``: stay in the initial gear).
    lockup
        Lock-up schedule (``None``: converter open throughout).
    lockup_at
        Alternatively, engage the lock-up clutch at this time [s] regardless of speed.
    neutral_at
        Select neutral at this time [s] (the engine-braking study's comparison).
    calibration
        Spark, Φ and EGR of the engine.
    """

    throttle: Callable[[float], float]
    brake: Callable[[float], float] = _zero
    shift: ShiftSchedule | None = field(default_factory=ShiftSchedule)
    lockup: LockupSchedule | None = None
    lockup_at: float | None = None
    lockup_capacity: float = 400.0
    neutral_at: float | None = None
    calibration: EngineCalibration = field(default_factory=EngineCalibration)
    measurements: tuple[str, ...] = ("vehicle.v", *EngineCalibration.measurements)

    def reset(self, t0: float) -> None:
        if self.shift is not None:
            self.shift.reset(1)
        if self.lockup is not None:
            self.lockup.reset()
        self._locked = False
        self._neutral = False
        self._shift_t = -1e9

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        inputs = {
            "brake.command": float(self.brake(t)),
            "converter.lockup_capacity": 0.0,
            **self.calibration.engine_inputs(float(self.throttle(t)), y),
        }
        modes: dict[str, str] = {}
        if self.neutral_at is not None and t >= self.neutral_at and not self._neutral:
            self._neutral = True
            modes["gearbox.gear"] = "N"
        if self.shift is not None and not self._neutral:
            previous = self.shift.gear
            gear = self.shift.update(t, y["vehicle.v"])
            if gear is not None:
                modes["gearbox.gear"] = str(gear)
                modes["gearbox.phase"] = "slip_up" if gear > previous else "slip_down"
                self._shift_t = t
        engaged = self._locked
        if self.lockup_at is not None and t >= self.lockup_at and not self._locked:
            engaged = True
        if self.lockup is not None:
            gear_now = self.shift.gear if self.shift is not None else 1
            change = self.lockup.update(y["vehicle.v"], gear_now, t - self._shift_t < 1.0)
            engaged = self.lockup.engaged if change is None else change
        if engaged != self._locked:
            modes["converter.lockup"] = "slip_forward" if engaged else "open"
            self._locked = engaged
        if self._locked:
            inputs["converter.lockup_capacity"] = self.lockup_capacity
        return Action(inputs, modes)
