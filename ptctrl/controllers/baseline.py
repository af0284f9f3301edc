"""The rule-based baseline: driver pedals, Table 3.3 shift schedule, lock-up schedule."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ptctrl.controllers.driver import Driver, DriverGains
from ptctrl.controllers.shift_schedule import LockupSchedule, ShiftSchedule
from ptctrl.cycles import DriveCycle
from ptctrl.sim.closed_loop import Action

__all__ = ["BaselineController", "EngineCalibration"]


@dataclass(frozen=True)
class EngineCalibration:
    """Fixed engine-control settings of the baseline ECU.

    Attributes
    ----------
    spark_advance
        Spark advance [rad BTDC].
    phi
        Equivalence ratio [1].
    egr_area
        EGR valve area [m²].
    """

    spark_advance: float = 0.0
    phi: float = 1.0
    egr_area: float = 0.0


@dataclass
class BaselineController:
    """Driver + shift schedule + lock-up schedule for the conventional powertrain.

    Follows the :class:`~ptctrl.sim.closed_loop.Controller` protocol. Signal and input
    names are those of :func:`ptctrl.powertrain.build_powertrain`.
    """

    cycle: DriveCycle
    mass: float
    road_load: tuple[float, float]
    gains: DriverGains = field(default_factory=DriverGains)
    shift: ShiftSchedule = field(default_factory=ShiftSchedule)
    lockup: LockupSchedule | None = field(default_factory=LockupSchedule)
    calibration: EngineCalibration = field(default_factory=EngineCalibration)
    measurements: tuple[str, ...] = ("vehicle.v",)

    def __post_init__(self) -> None:
        self.driver = Driver(self.cycle, self.mass, self.road_load, self.gains)
        self._shift_t = -1e9

    def reset(self, t0: float) -> None:
        self.driver.reset()
        self.shift.reset(1)
        if self.lockup is not None:
            self.lockup.reset()
        self._shift_t = -1e9

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        v = y["vehicle.v"]
        throttle, brake = self.driver.pedals(t, v)
        inputs = {
            "engine.throttle": throttle,
            "brake.command": brake,
            "engine.spark_advance": self.calibration.spark_advance,
            "engine.phi": self.calibration.phi,
            "engine.egr_area": self.calibration.egr_area,
        }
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
            inputs["converter.lockup_capacity"] = (
                self.lockup.capacity if self.lockup.engaged else 0.0
            )
        return Action(inputs, modes, {"gear": self.shift.gear})
