"""Rule-based controllers and what every controller shares: driver model, shift and lock-up
schedules, the drivability constraint set, the shift guard enforcing it, the slip-controlled
lock-up."""

from ptctrl.controllers.baseline import BaselineController, EngineCalibration
from ptctrl.controllers.drivability import (
    DrivabilityConstraints,
    DrivabilityReport,
    DrivabilityTrace,
    check_drivability,
)
from ptctrl.controllers.driver import Driver, DriverGains
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.open_loop import PedalProfile
from ptctrl.controllers.production import ProductionCalibration, ProductionController
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.controllers.shift_schedule import GuardedSchedules, LockupSchedule, ShiftSchedule

__all__ = [
    "BaselineController",
    "DrivabilityConstraints",
    "DrivabilityReport",
    "DrivabilityTrace",
    "Driver",
    "DriverGains",
    "EngineCalibration",
    "GuardedSchedules",
    "LockupCommand",
    "LockupSchedule",
    "PedalProfile",
    "ProductionCalibration",
    "ProductionController",
    "ShiftGuard",
    "ShiftSchedule",
    "check_drivability",
]
