"""Library of basic parts; each is a few equations on the plant core."""

from ptctrl.plant.library.mechanical import BearingFriction, Fixed, IdealGear, Inertia, SpringDamper
from ptctrl.plant.library.sources import ForceSource, SpeedSource, TorqueSource

__all__ = [
    "BearingFriction",
    "Fixed",
    "ForceSource",
    "IdealGear",
    "Inertia",
    "SpeedSource",
    "SpringDamper",
    "TorqueSource",
]
