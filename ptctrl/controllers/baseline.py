"""The rule-based baseline: driver pedals, Table 3.3 shift schedule, lock-up schedule."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ptctrl.controllers.driver import Driver, DriverGains
from ptctrl.controllers.shift_schedule import LockupSchedule, ShiftSchedule, schedule_modes
from ptctrl.cycles import DriveCycle
from ptctrl.sim.closed_loop import Action

__all__ = ["BaselineController", "EngineCalibration"]


@dataclass(frozen=True)
class EngineCalibration:
    """Engine-control settings of the baseline ECU.

    Attributes
    ----------
    spark_offset
        Spark advance relative to the engine's MBT timing [rad] (0: MBT; the ECU reads
        ``engine.spark_mbt`` every sample).
    phi
        Equivalence ratio at part load [1].
    phi_full_load
        Equivalence ratio above ``full_load_throttle`` (full-load enrichment) [1].
    full_load_throttle
        Throttle [1] above which the engine runs at ``phi_full_load``.
    egr_area
        EGR valve area [m²].
    """

    spark_offset: float = 0.0
    phi: float = 1.0
    phi_full_load: float = 1.1
    full_load_throttle: float = 0.95
    egr_area: float = 0.0

    #: Signals the ECU needs.
    measurements = ("engine.spark_mbt",)

    def engine_inputs(self, throttle: float, y: Mapping[str, float]) -> dict[str, float]:
        """Engine inputs for ``throttle`` given the measurements ``y``."""
        phi = self.phi_full_load if throttle > self.full_load_throttle else self.phi
        return {
            "engine.throttle": throttle,
            "engine.spark_advance": y["engine.spark_mbt"] + self.spark_offset,
            "engine.phi": phi,
            "engine.egr_area": self.egr_area,
        }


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
    measurements: tuple[str, ...] = ("vehicle.v", *EngineCalibration.measurements)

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
        inputs = {"brake.command": brake, **self.calibration.engine_inputs(throttle, y)}
        modes, self._shift_t = schedule_modes(self.shift, self.lockup, t, v, self._shift_t)
        if self.lockup is not None:
            inputs["converter.lockup_capacity"] = (
                self.lockup.capacity if self.lockup.engaged else 0.0
            )
        return Action(inputs, modes, {"gear": self.shift.gear})
