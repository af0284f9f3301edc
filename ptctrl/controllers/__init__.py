"""Rule-based controllers: driver model, shift and lock-up schedules, their composition."""

from ptctrl.controllers.baseline import BaselineController, EngineCalibration
from ptctrl.controllers.drivability import (
    DrivabilityConstraints,
    DrivabilityReport,
    DrivabilityTrace,
    check_drivability,
)
from ptctrl.controllers.driver import Driver, DriverGains
from ptctrl.controllers.open_loop import PedalProfile
from ptctrl.controllers.production import ProductionCalibration, ProductionController
from ptctrl.controllers.shift_schedule import LockupSchedule, ShiftSchedule

__all__ = [
    "BaselineController",
    "DrivabilityConstraints",
    "DrivabilityReport",
    "DrivabilityTrace",
    "Driver",
    "DriverGains",
    "EngineCalibration",
    "LockupSchedule",
    "PedalProfile",
    "ProductionCalibration",
    "ProductionController",
    "ShiftSchedule",
    "check_drivability",
]
