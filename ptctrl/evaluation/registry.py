"""Name → factory of the closed-loop controllers and plants (for the CLI and the studies).

A new controller plugs in by adding one entry to :data:`CONTROLLERS` (a
``"module:function"`` path, imported on use) or by calling :func:`register_controller`;
the CLI (``ptctrl closed-loop --controller NAME``) and the golden scenarios need no change.
A factory takes a :class:`ControllerContext` and returns any
:class:`~ptctrl.sim.Controller`. Plants work the same way through :data:`PLANTS`.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ptctrl.cycles import DriveCycle
from ptctrl.errors import PtctrlError
from ptctrl.plant import Plant
from ptctrl.sim import Controller

__all__ = [
    "CONTROLLERS",
    "PLANTS",
    "ControllerContext",
    "PlantSpec",
    "make_controller",
    "plant_spec",
    "register_controller",
]


@dataclass(frozen=True)
class ControllerContext:
    """What a controller factory gets.

    Attributes
    ----------
    cycle
        Reference trace.
    params
        Full plant parameter values by path (defaults merged with the overrides).
    dt
        Controller sample period [s].
    grade
        Road grade [rad] (constant) seen by the plant and previewed by MPCs.
    plant
        Plant name (:data:`PLANTS`).
    options
        Controller-specific options (e.g. ``{"solver": "rti-hpipm", "weights": {...}}``).
    """

    cycle: DriveCycle
    params: Mapping[str, float]
    dt: float = 0.1
    grade: float = 0.0
    plant: str = "mvem"
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlantSpec:
    """A plant for closed-loop runs: its builder and the engine variant of its parameters."""

    build: Callable[[], Plant]
    engine: str


def _baseline(ctx: ControllerContext) -> Controller:
    from ptctrl.powertrain import baseline_controller

    return baseline_controller(ctx.cycle, ctx.params)


def _mvem() -> Plant:
    from ptctrl.powertrain import build_powertrain

    return build_powertrain("mvem")


#: Controller name -> factory, or ``"module:function"`` imported on first use.
CONTROLLERS: dict[str, Callable[[ControllerContext], Controller] | str] = {
    "baseline": _baseline,
    "throttle-mpc": "ptctrl.mpc.throttle_mpc:from_context",
    "shift-mpc": "ptctrl.mpc.shift_mpc:from_context",
    "dp": "ptctrl.mpc.dp:from_context",
    "dp-mpc": "ptctrl.mpc.shift_mpc:dp_replay_from_context",
}


@functools.cache
def _multicycle() -> Plant:
    # one plant per process: its many mode combinations are assembled only once
    from ptctrl.powertrain import build_powertrain

    return build_powertrain("multicycle")


#: Plant name -> :class:`PlantSpec`.
PLANTS: dict[str, PlantSpec] = {
    "mvem": PlantSpec(_mvem, "mvem"),
    "multicycle": PlantSpec(_multicycle, "multicycle"),
}


def register_controller(name: str, factory: Callable[[ControllerContext], Controller]) -> None:
    """Add (or replace) a controller factory under ``name``."""
    CONTROLLERS[name] = factory


def _resolve(entry: Callable[[ControllerContext], Controller] | str) -> Callable[..., Controller]:
    if callable(entry):
        return entry
    module, _, attr = entry.partition(":")
    return getattr(importlib.import_module(module), attr)  # type: ignore[no-any-return]


def make_controller(name: str, ctx: ControllerContext) -> Controller:
    """The controller ``name`` for ``ctx``.

    Raises
    ------
    PtctrlError
        Unknown name.
    """
    if name not in CONTROLLERS:
        raise PtctrlError(f"unknown controller '{name}'; known: {', '.join(CONTROLLERS)}")
    return _resolve(CONTROLLERS[name])(ctx)


def plant_spec(name: str) -> PlantSpec:
    """The :class:`PlantSpec` of ``name``."""
    if name not in PLANTS:
        raise PtctrlError(f"unknown plant '{name}'; known: {', '.join(PLANTS)}")
    return PLANTS[name]
