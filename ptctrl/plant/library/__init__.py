"""Library of basic parts; each is a few equations on the plant core."""

from ptctrl.plant.library.clutches import FrictionClutch, OneWayClutch
from ptctrl.plant.library.electrical import PMDCMotor
from ptctrl.plant.library.mechanical import BearingFriction, Fixed, IdealGear, Inertia, SpringDamper
from ptctrl.plant.library.sampling import TriggeredSampler
from ptctrl.plant.library.sensors import PowerSensor, SpeedSensor, TorqueSensor
from ptctrl.plant.library.signals import PID, Switch
from ptctrl.plant.library.sources import ForceSource, SpeedSource, TorqueSource
from ptctrl.plant.library.translational import FixedT, IdealRollingWheel, LinearDamperT, Mass

__all__ = [
    "PID",
    "BearingFriction",
    "Fixed",
    "FixedT",
    "ForceSource",
    "FrictionClutch",
    "IdealGear",
    "IdealRollingWheel",
    "Inertia",
    "LinearDamperT",
    "Mass",
    "OneWayClutch",
    "PMDCMotor",
    "PowerSensor",
    "SpeedSensor",
    "SpeedSource",
    "SpringDamper",
    "Switch",
    "TorqueSensor",
    "TorqueSource",
    "TriggeredSampler",
]
