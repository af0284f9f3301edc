"""The rule-based baseline: driver pedals, Table 3.3 shift schedule, lock-up schedule."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

from ptctrl.controllers.drivability import DrivabilityConstraints
from ptctrl.controllers.driver import Driver, DriverGains
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.controllers.shift_schedule import (
    GuardedSchedules,
    LockupSchedule,
    ShiftSchedule,
    schedule_modes,
)
from ptctrl.cycles import DriveCycle
from ptctrl.plant.driveline import RoadLoad
from ptctrl.plant.parameters import ParameterSet, load_parameters, packaged_parameter_file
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


#: The shipped parameter file of the sedan's driveline (its ratios for the default guard).
DRIVELINE_FILE = "sedan_driveline"


@functools.cache
def _driveline() -> ParameterSet:
    return load_parameters(packaged_parameter_file(DRIVELINE_FILE))


def _default_guard() -> ShiftGuard:
    # the shipped sedan's ratios; from_parameters builds the guard of the car at hand
    return ShiftGuard.from_parameters(_driveline())


@dataclass
class BaselineController:
    """Driver + shift schedule + lock-up schedule for the conventional powertrain.

    Follows the :class:`~ptctrl.sim.closed_loop.Controller` protocol. Signal and input
    names are those of :func:`ptctrl.powertrain.build_powertrain`. The schedules keep
    Table 3.3's thresholds; their requests pass ``guard`` and the clutch closes by slip
    control (:class:`~ptctrl.controllers.shift_schedule.GuardedSchedules`).

    Attributes
    ----------
    guard
        The drivability gate of every gear and lock-up request (default: the shipped
        constraint set on the shipped sedan's ratios, ``sedan_driveline``;
        :meth:`from_parameters` builds it from the car's). ``None``: the thesis
        schedules as they were, unguarded, with the one-step lock-up (a controller built
        without the constraint set, for comparison).
    lockup_command
        The slip-controlled engagement (with ``guard`` only).
    initial_gear
        Gear at the start of a run (1 from a standstill; a mid-cycle start's gear).
    initial_pedal
        Pedal of the trimmed start (throttle, brake as its negative, [1]): the driver's
        first command, its integral set to match (``None``: from zero).
    """

    cycle: DriveCycle
    mass: float
    road_load: tuple[float, float]
    gains: DriverGains = field(default_factory=DriverGains)
    shift: ShiftSchedule = field(default_factory=ShiftSchedule)
    lockup: LockupSchedule | None = field(default_factory=LockupSchedule)
    calibration: EngineCalibration = field(default_factory=EngineCalibration)
    guard: ShiftGuard | None = field(default_factory=_default_guard)
    lockup_command: LockupCommand = field(default_factory=LockupCommand)
    initial_gear: int = 1
    initial_pedal: float | None = None
    measurements: tuple[str, ...] = (
        "vehicle.v",
        *EngineCalibration.measurements,
        *LockupCommand.measurements,
    )

    def __post_init__(self) -> None:
        self.driver = Driver(self.cycle, self.mass, self.road_load, self.gains)
        self._shift_t = -1e9
        self.schedules = (
            None
            if self.guard is None
            else GuardedSchedules(self.shift, self.lockup, self.guard, self.lockup_command)
        )

    @classmethod
    def from_parameters(
        cls,
        cycle: DriveCycle,
        params: Mapping[str, float],
        *,
        constraints: DrivabilityConstraints | None = None,
        initial_gear: int = 1,
        initial_pedal: float | None = None,
    ) -> BaselineController:
        """The thesis baseline for the car of ``params`` (powertrain parameters by path):
        the driver's feed-forward on the plant's :class:`~ptctrl.plant.driveline.RoadLoad`,
        the guard on the car's overall ratios and ``constraints`` (default: the shipped
        set with the ``drivability.`` paths of ``params`` as overrides)."""
        road = RoadLoad.from_parameters(params)
        return cls(
            cycle,
            mass=road.m,
            road_load=(road.f0, road.f2),
            guard=ShiftGuard.from_parameters(params, constraints),
            initial_gear=initial_gear,
            initial_pedal=initial_pedal,
        )

    @property
    def gear(self) -> int:
        """The gear last commanded."""
        return self.shift.gear

    def reset(self, t0: float) -> None:
        self.driver.reset(self.initial_pedal)
        if self.schedules is not None:
            self.schedules.reset(self.initial_gear)
        else:
            self.shift.reset(self.initial_gear)
            if self.lockup is not None:
                self.lockup.reset()
        self._shift_t = -1e9

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        v = y["vehicle.v"]
        throttle, brake = self.driver.pedals(t, v)
        inputs = {"brake.command": brake, **self.calibration.engine_inputs(throttle, y)}
        if self.schedules is not None:
            modes, capacity = self.schedules.step(t, v, y)
            inputs["converter.lockup_capacity"] = capacity
            info = {"gear": self.shift.gear, "lockup": self.lockup_command.state}
            return Action(inputs, modes, info)
        modes, self._shift_t = schedule_modes(self.shift, self.lockup, t, v, self._shift_t)
        if self.lockup is not None:
            inputs["converter.lockup_capacity"] = (
                self.lockup.capacity if self.lockup.engaged else 0.0
            )
        return Action(inputs, modes, {"gear": self.shift.gear})
