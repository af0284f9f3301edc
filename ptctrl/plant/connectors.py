"""Connectors: one across/through pair per physical port, plus real signal ports.

Sign convention (as in Modelica's Rotational library): the through variable of a flange
is the torque (force) that acts *on the component* through that flange, positive in the
direction of positive speed. At a node where flanges meet, the across variables are equal
and the through variables sum to zero. A torque source applying ``T`` to the shaft it
drives therefore sees ``flange.tau = -T`` on its own flange.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    from ptctrl.plant.component import Component

__all__ = ["Flange", "Port", "RealInput", "RealOutput", "TFlange"]


@dataclass(eq=False)
class Port:
    """Base of every port; ``path`` is ``"<component>.<port>"``."""

    owner: Component
    name: str
    optional: bool = False

    @property
    def path(self) -> str:
        return f"{self.owner.name}.{self.name}"

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.path})"


@dataclass(eq=False, repr=False)
class Flange(Port):
    """Rotational flange: speed ``w`` [rad/s] across, torque ``tau`` [N·m] through.

    An optional flange left unconnected carries zero torque (a free shaft end).
    """

    w: ca.SX = field(init=False)
    tau: ca.SX = field(init=False)

    across_unit = "rad/s"
    through_unit = "N*m"

    def __post_init__(self) -> None:
        self.w = ca.SX.sym(f"{self.path}.w")
        self.tau = ca.SX.sym(f"{self.path}.tau")

    @property
    def across(self) -> ca.SX:
        return self.w

    @property
    def through(self) -> ca.SX:
        return self.tau


@dataclass(eq=False, repr=False)
class TFlange(Port):
    """Translational flange: velocity ``v`` [m/s] across, force ``f`` [N] through."""

    v: ca.SX = field(init=False)
    f: ca.SX = field(init=False)

    across_unit = "m/s"
    through_unit = "N"

    def __post_init__(self) -> None:
        self.v = ca.SX.sym(f"{self.path}.v")
        self.f = ca.SX.sym(f"{self.path}.f")

    @property
    def across(self) -> ca.SX:
        return self.v

    @property
    def through(self) -> ca.SX:
        return self.f


@dataclass(eq=False, repr=False)
class RealInput(Port):
    """Real signal input. Unconnected inputs become inputs of the assembled plant."""

    unit: str = "1"
    sym: ca.SX = field(init=False)

    def __post_init__(self) -> None:
        self.sym = ca.SX.sym(self.path)


@dataclass(eq=False, repr=False)
class RealOutput(Port):
    """Real signal output; its value is set by the owning component's equations."""

    unit: str = "1"
    sym: ca.SX = field(init=False)

    def __post_init__(self) -> None:
        self.sym = ca.SX.sym(self.path)
