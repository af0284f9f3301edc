"""Driveline components: automatic gearbox, disc brake, tire, vehicle (and its road load)."""

from ptctrl.plant.driveline.brake import DiscBrake
from ptctrl.plant.driveline.gearbox import GEARS, AutomaticGearbox
from ptctrl.plant.driveline.tire import Tire
from ptctrl.plant.driveline.vehicle import RoadLoad, Vehicle

__all__ = ["GEARS", "AutomaticGearbox", "DiscBrake", "RoadLoad", "Tire", "Vehicle"]
