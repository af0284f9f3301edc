"""Driveline components: automatic gearbox, disc brake, tire, vehicle."""

from ptctrl.plant.driveline.brake import DiscBrake
from ptctrl.plant.driveline.gearbox import GEARS, AutomaticGearbox
from ptctrl.plant.driveline.tire import Tire
from ptctrl.plant.driveline.vehicle import Vehicle

__all__ = ["GEARS", "AutomaticGearbox", "DiscBrake", "Tire", "Vehicle"]
