"""Name → factory of the closed-loop controllers and plants (for the CLI and the studies).

A new controller plugs in by adding one entry to :data:`CONTROLLERS` or by calling
:func:`register_controller`; the CLI (``ptctrl closed-loop --controller NAME``) and the
golden scenarios need no change. A factory takes a :class:`ControllerContext` and returns
any :class:`~ptctrl.sim.Controller`, built through the controller's public constructor
(the controllers know nothing of the harness). The factories import their controller
when called, so that listing the names (the CLI's ``--help``) loads no MPC. Plants work
the same way through :data:`PLANTS`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from ptctrl.controllers.drivability import DrivabilityConstraints
from ptctrl.cycles import DriveCycle
from ptctrl.errors import PtctrlError
from ptctrl.plant import Plant
from ptctrl.sim import Controller

__all__ = [
    "CONTROLLERS",
    "PLANTS",
    "ControllerContext",
    "PlantSpec",
    "baseline",
    "dp",
    "dp_mpc",
    "make_controller",
    "plant_spec",
    "production",
    "register_controller",
    "shift_mpc",
    "throttle_mpc",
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
    initial_gear
        Gear the plant starts in (1 from a standstill; a mid-cycle start's trimmed gear).
    initial_pedal
        A mid-cycle start's trimmed pedal (throttle minus brake) [1], for a bumpless start
        of the controllers whose driver integrates a pedal; ``None`` from a standstill.
    """

    cycle: DriveCycle
    params: Mapping[str, float]
    dt: float = 0.1
    grade: float = 0.0
    plant: str = "mvem"
    options: Mapping[str, Any] = field(default_factory=dict)
    initial_gear: int = 1
    initial_pedal: float | None = None

    @property
    def constraints(self) -> DrivabilityConstraints:
        """The drivability constraint set every controller keeps: the shipped
        ``[drivability]`` table with the ``drivability.`` paths of ``params`` as
        overrides."""
        return DrivabilityConstraints.from_parameters(self.params)


@dataclass(frozen=True)
class PlantSpec:
    """A plant for closed-loop runs: its builder and the engine variant of its parameters."""

    build: Callable[[], Plant]
    engine: str


def baseline(ctx: ControllerContext) -> Controller:
    """The rule-based baseline: Table 3.3 schedules behind the shift guard of the
    constraint set, slip-controlled lock-up
    (:meth:`~ptctrl.controllers.baseline.BaselineController.from_parameters`), starting in
    ``ctx.initial_gear``."""
    from ptctrl.controllers.baseline import BaselineController

    return BaselineController.from_parameters(
        ctx.cycle,
        ctx.params,
        constraints=ctx.constraints,
        initial_gear=ctx.initial_gear,
        initial_pedal=ctx.initial_pedal,
    )


def production(ctx: ControllerContext) -> Controller:
    """The production-like baseline
    (:meth:`~ptctrl.controllers.production.ProductionController.from_parameters`):
    pedal-dependent shift lines with kickdown and early slip-controlled lock-up within the
    drivability constraints, the thesis baseline's driver; starts in ``ctx.initial_gear``."""
    from ptctrl.controllers.production import ProductionController

    return ProductionController.from_parameters(
        ctx.cycle,
        ctx.params,
        constraints=ctx.constraints,
        initial_gear=ctx.initial_gear,
        initial_pedal=ctx.initial_pedal,
    )


def throttle_mpc(ctx: ControllerContext) -> Controller:
    """A :class:`~ptctrl.mpc.throttle_mpc.ThrottleMpc` on ``ctx``.

    Options: ``solver`` (name), ``horizon`` (stages), ``weights`` (dict of
    :class:`~ptctrl.mpc.problem.Weights` fields), ``max_iter``.
    """
    from ptctrl.mpc.problem import MpcProblem
    from ptctrl.mpc.throttle_mpc import ThrottleMpc

    opts = dict(ctx.options)
    problem = MpcProblem(sample_time=ctx.dt)
    changes = {k: opts[k] for k in ("solver", "horizon", "max_iter") if k in opts}
    if changes:
        problem = replace(problem, **changes)
    if opts.get("weights"):
        problem = problem.with_weights(**opts["weights"])
    from ptctrl.controllers.shift_guard import ShiftGuard

    return ThrottleMpc(
        ctx.cycle,
        problem,
        params=dict(ctx.params),
        grade=ctx.grade,
        guard=ShiftGuard.from_parameters(ctx.params, ctx.constraints),
        initial_gear=ctx.initial_gear,
    )


def _shift_mpc(ctx: ControllerContext, *, replay_dp: bool) -> Controller:
    from ptctrl.controllers.shift_guard import ShiftGuard
    from ptctrl.mpc.dp import DpSettings, optimal_gears
    from ptctrl.mpc.problem import MpcProblem
    from ptctrl.mpc.quasi_static import cached_model
    from ptctrl.mpc.shift_mpc import WEIGHTS, ShiftMpc, ShiftMpcSettings

    opts = dict(ctx.options)
    keys = (
        "gear_method",
        "throttle",
        "horizon_s",
        "max_shifts",
        "distance_time_constant_s",
        "distance_offset_max",
    )
    settings = ShiftMpcSettings(
        **{k: opts[k] for k in keys if k in opts},
        costs=DpSettings(**dict(opts.get("costs", {}))),
    )
    problem = MpcProblem(sample_time=ctx.dt)
    changes = {k: opts[k] for k in ("solver", "horizon", "max_iter") if k in opts}
    if changes:
        problem = replace(problem, **changes)
    problem = problem.with_weights(**{**WEIGHTS, **dict(opts.get("weights", {}))})
    model = cached_model(ctx.params, torque_reserve=settings.costs.torque_reserve)
    replay = (
        optimal_gears(
            ctx.cycle,
            model=model,
            settings=settings.costs,
            grade=ctx.grade,
            initial_gear=ctx.initial_gear,
        )
        if replay_dp
        else None
    )
    return ShiftMpc(
        ctx.cycle,
        settings,
        problem,
        params=dict(ctx.params),
        grade=ctx.grade,
        model=model,
        replay=replay,
        guard=ShiftGuard.from_parameters(ctx.params, ctx.constraints),
        initial_gear=ctx.initial_gear,
    )


def shift_mpc(ctx: ControllerContext) -> Controller:
    """A :class:`~ptctrl.mpc.shift_mpc.ShiftMpc` on ``ctx``.

    Options: ``gear_method``, ``throttle``, ``horizon_s``, ``max_shifts``
    (see :class:`~ptctrl.mpc.shift_mpc.ShiftMpcSettings`), ``costs`` (dict of
    :class:`~ptctrl.mpc.dp.DpSettings` fields), ``solver``, ``horizon``, ``max_iter`` and
    ``weights`` of the throttle-MPC problem (over :data:`~ptctrl.mpc.shift_mpc.WEIGHTS`).
    The dwell, the engine-speed limits and the lock-up floors are those of
    ``ctx.constraints`` (the ``drivability.`` parameters), enforced by its
    :class:`~ptctrl.controllers.shift_guard.ShiftGuard`.
    """
    return _shift_mpc(ctx, replay_dp=False)


def dp_mpc(ctx: ControllerContext) -> Controller:
    """The DP optimum's gears and lock-up (:func:`~ptctrl.mpc.dp.optimal_gears` with the
    ``costs`` option) replayed by a :class:`~ptctrl.mpc.shift_mpc.ShiftMpc` whose throttle
    MPC drives: a like-for-like reference for the gear planner (options as
    :func:`shift_mpc`)."""
    return _shift_mpc(ctx, replay_dp=True)


def dp(ctx: ControllerContext) -> Controller:
    """The DP optimum of ``ctx.cycle`` replayed by a :class:`~ptctrl.mpc.dp.DpController`,
    with the baseline driver's pedals and the slip-controlled lock-up on the quasi-static
    model's converter characteristic (as the shift MPC's).

    Options: ``settings`` (dict of :class:`~ptctrl.mpc.dp.DpSettings` fields), ``lead_s``.
    """
    from ptctrl.controllers.lockup import LockupCommand
    from ptctrl.controllers.shift_guard import ShiftGuard
    from ptctrl.mpc.dp import DpController, DpSettings, optimal_gears, road_load
    from ptctrl.mpc.quasi_static import cached_model

    opts = dict(ctx.options)
    settings = DpSettings(**dict(opts.get("settings", {})))
    model = cached_model(ctx.params, torque_reserve=settings.torque_reserve)
    plan = optimal_gears(
        ctx.cycle,
        model=model,
        settings=settings,
        grade=ctx.grade,
        initial_gear=ctx.initial_gear,
    )
    mass, road = road_load(ctx.params)
    return DpController(
        plan,
        ctx.cycle,
        mass,
        road,
        lockup=LockupCommand(converter=model.converter),
        lead_s=float(opts.get("lead_s", 0.0)),
        guard=ShiftGuard.from_parameters(ctx.params, ctx.constraints),
        initial_gear=ctx.initial_gear,
    )


def _mvem() -> Plant:
    from ptctrl.powertrain import build_powertrain

    return build_powertrain("mvem")


#: Controller name -> factory. ``"thesis"`` is the Table 3.3 baseline under the name that
#: sets it apart from ``"production"``; ``"baseline"`` stays the same controller.
CONTROLLERS: dict[str, Callable[[ControllerContext], Controller]] = {
    "baseline": baseline,
    "thesis": baseline,
    "production": production,
    "throttle-mpc": throttle_mpc,
    "shift-mpc": shift_mpc,
    "dp": dp,
    "dp-mpc": dp_mpc,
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


def make_controller(name: str, ctx: ControllerContext) -> Controller:
    """The controller ``name`` for ``ctx``.

    Raises
    ------
    PtctrlError
        Unknown name.
    """
    if name not in CONTROLLERS:
        raise PtctrlError(f"unknown controller '{name}'; known: {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name](ctx)


def plant_spec(name: str) -> PlantSpec:
    """The :class:`PlantSpec` of ``name``."""
    if name not in PLANTS:
        raise PtctrlError(f"unknown plant '{name}'; known: {', '.join(PLANTS)}")
    return PLANTS[name]
