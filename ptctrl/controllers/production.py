"""A production-like 4-speed baseline: pedal-dependent shift lines, kickdown, early
slip-controlled lock-up, all within the drivability constraints (issue 15).

What a current 4-speed TCU calibration does, in contrast to the thesis' Table 3.3
schedule (:class:`~ptctrl.controllers.baseline.BaselineController`, speed thresholds only,
lock-up above 55 km/h): the shift points move with the accelerator pedal (early
upshifts at a light pedal, late ones at a heavy pedal), the downshift lines lie below the
upshift lines (hysteresis), a pedal at the floor drops as many gears as the engine speed
allows (kickdown), and the converter locks in 3rd and 4th as soon as the locked engine
speed clears the constraint set's lugging limit, closing the slip under slip control. The
driver (:class:`~ptctrl.controllers.driver.Driver`, with the plant's road
load as feed-forward) and the engine calibration are the thesis baseline's, so a
comparison of the two measures the transmission control alone.

The calibration is the ``[production_shift]`` and ``[production_lockup]`` tables of
``ptctrl/data/params/sedan_calibration.toml`` (:class:`ProductionCalibration`).

Every gear and lock-up request passes the one drivability gate,
:class:`~ptctrl.controllers.shift_guard.ShiftGuard` (dwell, reversal, shift rate, engine
speed after a shift, lock-up only in an engaged gear above its floor), with the
calibration's own margins and dwells as the guard's settings; the clutch closes by the one
slip controller, :class:`~ptctrl.controllers.lockup.LockupCommand` (without a converter
map at this layer), set from the ``[production_lockup]`` table
(:meth:`ProductionCalibration.lockup_command`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ptctrl.controllers.baseline import EngineCalibration
from ptctrl.controllers.drivability import DrivabilityConstraints, calibration_values
from ptctrl.controllers.driver import Driver, DriverGains
from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.shift_guard import ShiftGuard, overall_ratios
from ptctrl.cycles import DriveCycle
from ptctrl.errors import ParameterError
from ptctrl.plant.component import Parameter
from ptctrl.plant.driveline import RoadLoad
from ptctrl.sim.closed_loop import Action

__all__ = [
    "ProductionCalibration",
    "ProductionController",
    "overall_ratios",
]

_GEARS = (1, 2, 3, 4)


def _declare(unit: str, doc: str, **bounds: Any) -> Parameter:
    return Parameter(unit, None, doc=doc, **bounds)


_SHIFT: dict[str, Parameter] = {
    "pedal_light": _declare("1", "pedal up to which the light-pedal lines hold", lower=0.0),
    "pedal_heavy": _declare("1", "pedal from which the heavy-pedal lines hold", upper=1.0),
    **{
        f"{kind}_{g}_{end}": _declare(
            "m/s", f"{kind}shift line {g}<->{g + 1}, {end} pedal", positive=True
        )
        for kind in ("up", "down")
        for g in (1, 2, 3)
        for end in ("light", "heavy")
    },
    "kickdown_pedal": _declare("1", "pedal of a kickdown", positive=True, upper=1.0),
    "pedal_filter": _declare("s", "time constant of the pedal the lines read", lower=0.0),
    "min_dwell": _declare("s", "least time between two shifts", lower=0.0),
    "reversal_dwell": _declare("s", "least time before a shift reverses the last", lower=0.0),
    "upshift_margin": _declare("rad/s", "margin above the least speed after an upshift", lower=0.0),
    "downshift_margin": _declare(
        "rad/s", "margin below the largest speed after a downshift", lower=0.0
    ),
}

_LOCKUP: dict[str, Parameter] = {
    "lowest_gear": _declare("1", "lowest gear with lock-up", lower=1.0, upper=4.0),
    "engage_margin": _declare(
        "rad/s", "engage above the gear's least locked speed + this", lower=0.0
    ),
    "release_margin": _declare(
        "rad/s", "release below the gear's least locked speed + this", lower=0.0
    ),
    "max_pedal": _declare("1", "largest filtered pedal of an engagement", lower=0.0),
    "release_pedal": _declare("1", "filtered pedal above which the clutch releases", lower=0.0),
    "after_shift": _declare("s", "no engagement this long after a shift", lower=0.0),
    "capacity": _declare("N*m", "holding capacity once locked", positive=True),
    "engage_rate": _declare("1", "rise of the capacity while slipping [N*m/s]", positive=True),
    "near_slip": _declare("rad/s", "slip within which the capacity holds the engine", lower=0.0),
    "hold_margin": _declare("N*m", "capacity above the engine torque near the lock-in", lower=0.0),
}


@dataclass(frozen=True)
class ProductionCalibration:
    """The production baseline's shift map and lock-up calibration.

    A shift line is a vehicle speed as a function of the (filtered) accelerator pedal:
    its ``light`` value up to ``pedal_light``, its ``heavy`` value from ``pedal_heavy``,
    linear in between. The shipped lines (km/h, light → heavy pedal) are upshifts 1→2
    20 → 55, 2→3 32 → 90, 3→4 45 → 130 and downshifts 2→1 10 → 30, 3→2 22 → 60,
    4→3 35 → 95: at a light pedal each upshift lands the engine near 1000–1200 rpm, at
    full pedal near 4000–5000 rpm; each downshift line is 10–35 km/h below its upshift
    line, so a cruise never sits between them.

    Attributes
    ----------
    up_light, up_heavy
        Upshift speeds k → k+1 (k = 1, 2, 3) at light and heavy pedal [m/s].
    down_light, down_heavy
        Downshift speeds k+1 → k (k = 1, 2, 3) at light and heavy pedal [m/s].
    pedal_light, pedal_heavy
        Pedal [1] up to which / from which the light / heavy lines hold.
    kickdown_pedal
        Pedal [1] (unfiltered) at which the map drops as many gears as allowed.
    pedal_filter_s
        Time constant of the first-order filter on the pedal the lines read [s] (the
        driver's PI ripple does not move the shift points).
    min_dwell_s
        Least time between two shifts [s] (at least the constraint set's dwell is kept).
    reversal_dwell_s
        Least time before a shift in the other direction [s] (kickdown excepted).
    upshift_margin, downshift_margin
        Predicted turbine speed kept above the constraint set's least speed after an
        upshift, below its largest after a downshift [rad/s].
    lockup_lowest_gear
        Lowest gear with lock-up (3: lock-up in 3rd and 4th).
    lockup_engage_margin, lockup_release_margin
        The clutch engages when the turbine speed exceeds the gear's least locked engine
        speed plus the first, releases below it plus the second [rad/s].
    lockup_max_pedal, lockup_release_pedal
        Filtered pedal [1] up to which the clutch engages, above which it releases.
    lockup_after_shift_s
        No engagement this long after a shift [s].
    lockup_capacity
        Holding capacity once locked [N·m].
    lockup_engage_rate
        Rise of the capacity at the start of an engagement [N·m/s] (the
        :class:`~ptctrl.controllers.lockup.LockupCommand` fade-in).
    lockup_near_slip, lockup_hold_margin
        Within ``lockup_near_slip`` [rad/s] of locking, the capacity is at least the engine
        torque plus ``lockup_hold_margin`` [N·m], so that the clutch holds when it locks.
    """

    up_light: tuple[float, float, float]
    up_heavy: tuple[float, float, float]
    down_light: tuple[float, float, float]
    down_heavy: tuple[float, float, float]
    pedal_light: float
    pedal_heavy: float
    kickdown_pedal: float
    pedal_filter_s: float
    min_dwell_s: float
    reversal_dwell_s: float
    upshift_margin: float
    downshift_margin: float
    lockup_lowest_gear: int
    lockup_engage_margin: float
    lockup_release_margin: float
    lockup_max_pedal: float
    lockup_release_pedal: float
    lockup_after_shift_s: float
    lockup_capacity: float
    lockup_engage_rate: float
    lockup_near_slip: float
    lockup_hold_margin: float

    def __post_init__(self) -> None:
        if not self.pedal_light < self.pedal_heavy:
            raise ParameterError("production_shift: pedal_light must be below pedal_heavy")
        for k in range(3):
            for end, up, down in (
                ("light", self.up_light, self.down_light),
                ("heavy", self.up_heavy, self.down_heavy),
            ):
                if not down[k] < up[k]:
                    raise ParameterError(
                        f"production_shift: down_{k + 1}_{end} must be below up_{k + 1}_{end}"
                        " (hysteresis)"
                    )

    @classmethod
    def from_parameters(cls, params: Mapping[str, float] | None = None) -> ProductionCalibration:
        """The shipped calibration with overrides by path (``"production_shift.up_1_light"``,
        SI units; other paths ignored).

        Raises
        ------
        ParameterError
            See :func:`~ptctrl.controllers.drivability.calibration_values`; a downshift line
            not below its upshift line.
        """
        s = calibration_values("production_shift", _SHIFT, params)
        lu = calibration_values("production_lockup", _LOCKUP, params)

        def line(kind: str, end: str) -> tuple[float, float, float]:
            return (s[f"{kind}_1_{end}"], s[f"{kind}_2_{end}"], s[f"{kind}_3_{end}"])

        return cls(
            up_light=line("up", "light"),
            up_heavy=line("up", "heavy"),
            down_light=line("down", "light"),
            down_heavy=line("down", "heavy"),
            pedal_light=s["pedal_light"],
            pedal_heavy=s["pedal_heavy"],
            kickdown_pedal=s["kickdown_pedal"],
            pedal_filter_s=s["pedal_filter"],
            min_dwell_s=s["min_dwell"],
            reversal_dwell_s=s["reversal_dwell"],
            upshift_margin=s["upshift_margin"],
            downshift_margin=s["downshift_margin"],
            lockup_lowest_gear=int(lu["lowest_gear"]),
            lockup_engage_margin=lu["engage_margin"],
            lockup_release_margin=lu["release_margin"],
            lockup_max_pedal=lu["max_pedal"],
            lockup_release_pedal=lu["release_pedal"],
            lockup_after_shift_s=lu["after_shift"],
            lockup_capacity=lu["capacity"],
            lockup_engage_rate=lu["engage_rate"],
            lockup_near_slip=lu["near_slip"],
            lockup_hold_margin=lu["hold_margin"],
        )

    def _line(self, light: float, heavy: float, pedal: float) -> float:
        x = (pedal - self.pedal_light) / (self.pedal_heavy - self.pedal_light)
        return light + float(np.clip(x, 0.0, 1.0)) * (heavy - light)

    def lockup_command(self) -> LockupCommand:
        """The slip-controlled lock-up with this calibration's capacity, fade-in rate and
        hold settings (no converter map: the feed-forward of the engine torque)."""
        return LockupCommand(
            capacity=self.lockup_capacity,
            engage_rate=self.lockup_engage_rate,
            near_slip=self.lockup_near_slip,
            hold_margin=self.lockup_hold_margin,
        )

    def gear_at(self, speed_mps: float, pedal: float = 0.0) -> int:
        """The map's gear at a steady ``speed_mps`` [m/s] reached by accelerating at
        ``pedal`` [1] (above every upshift line it passed): the start gear of a mid-cycle
        start (light pedal by default)."""
        return 1 + sum(1 for g in _GEARS[:-1] if speed_mps > self.upshift_speed(g, pedal))

    def upshift_speed(self, gear: int, pedal: float) -> float:
        """Vehicle speed [m/s] above which ``gear`` (1–3) shifts up at ``pedal`` [1]."""
        return self._line(self.up_light[gear - 1], self.up_heavy[gear - 1], pedal)

    def downshift_speed(self, gear: int, pedal: float) -> float:
        """Vehicle speed [m/s] below which ``gear`` (2–4) shifts down at ``pedal`` [1]."""
        return self._line(self.down_light[gear - 2], self.down_heavy[gear - 2], pedal)


@dataclass
class ProductionController:
    """Driver + pedal-dependent shift map with kickdown + early slip-controlled lock-up.

    Follows the :class:`~ptctrl.sim.closed_loop.Controller` protocol (signal and input
    names of :func:`ptctrl.powertrain.build_powertrain`). The map asks for a gear (an
    upshift above the upshift line at the filtered pedal, one gear down below the
    downshift line, as many as the lines ask on a kickdown) and the lock-up (3rd and 4th
    at a moderate pedal); :attr:`guard` grants what the constraint set allows — no shift
    within the dwell (the calibration's, at least the constraint set's), none reversing
    the last within ``reversal_dwell_s``, none beyond the shift rate, an upshift only if
    the turbine speed in the new gear clears the least engine speed after an upshift plus
    ``upshift_margin``, a downshift (a kickdown too) only down to the gear that stays below
    the largest minus ``downshift_margin``, the lock-up only in an engaged gear, not within
    ``lockup_after_shift_s`` of a shift, engaged above the gear's least locked speed plus
    ``lockup_engage_margin`` and released below it plus ``lockup_release_margin`` (and
    before every shift). The clutch closes by :attr:`lockup`, the one slip controller.

    Parameters
    ----------
    cycle
        Reference trace.
    mass
        Vehicle mass [kg] for the driver's feed-forward.
    road_load
        ``(f0, f2)`` of the driver's feed-forward [N], [N·s²/m²].
    ratios
        Turbine speed per vehicle speed in gears 1–4 [rad/s per m/s]
        (:func:`overall_ratios`).
    calibration
        Shift map and lock-up calibration (default: the shipped one).
    constraints
        The drivability constraint set it keeps (default: the shipped one).
    gains, engine
        Driver gains and engine calibration (the thesis baseline's by default).
    initial_gear
        Gear at the start of a run (1 from a standstill; a mid-cycle start's gear).
    initial_pedal
        Pedal of the trimmed start (throttle, brake as its negative, [1]): the driver's
        first command, its integral set to match (``None``: from zero).
    """

    cycle: DriveCycle
    mass: float
    road_load: tuple[float, float]
    ratios: tuple[float, ...]
    calibration: ProductionCalibration = field(
        default_factory=ProductionCalibration.from_parameters
    )
    constraints: DrivabilityConstraints = field(default_factory=DrivabilityConstraints.default)
    gains: DriverGains = field(default_factory=DriverGains)
    engine: EngineCalibration = field(default_factory=EngineCalibration)
    initial_gear: int = 1
    initial_pedal: float | None = None
    measurements: tuple[str, ...] = (
        "vehicle.v",
        *EngineCalibration.measurements,
        *LockupCommand.measurements,
    )

    def __post_init__(self) -> None:
        self.driver = Driver(self.cycle, self.mass, self.road_load, self.gains)
        self.lockup = self.calibration.lockup_command()
        self.reset(0.0)

    def _guard(self) -> ShiftGuard:
        c, k = self.calibration, self.constraints
        # the calibration's dwell is longer than the constraint set's: the guard keeps it
        dwell = max(c.min_dwell_s, k.min_dwell_s)
        return ShiftGuard(
            tuple(self.ratios),
            replace(k, min_dwell_s=dwell),
            upshift_margin=c.upshift_margin,
            downshift_margin=c.downshift_margin,
            reversal_dwell_s=c.reversal_dwell_s,
            lockup_settle_s=c.lockup_after_shift_s,
            lockup_engage_margin=c.lockup_engage_margin,
            lockup_release_margin=c.lockup_release_margin,
        )

    @classmethod
    def from_parameters(
        cls,
        cycle: DriveCycle,
        params: Mapping[str, float],
        *,
        calibration: ProductionCalibration | None = None,
        constraints: DrivabilityConstraints | None = None,
        initial_gear: int = 1,
        initial_pedal: float | None = None,
    ) -> ProductionController:
        """The controller for the car of ``params`` (powertrain parameters by path; the
        driver's feed-forward uses the plant's :class:`~ptctrl.plant.driveline.RoadLoad`,
        as the thesis baseline's); ``calibration`` and ``constraints`` default to the
        shipped tables with the ``production_*.`` and ``drivability.`` paths of ``params``
        as overrides."""
        road = RoadLoad.from_parameters(params)
        return cls(
            cycle,
            mass=road.m,
            road_load=(road.f0, road.f2),
            ratios=overall_ratios(params),
            calibration=calibration or ProductionCalibration.from_parameters(params),
            constraints=constraints or DrivabilityConstraints.from_parameters(params),
            initial_gear=initial_gear,
            initial_pedal=initial_pedal,
        )

    @property
    def gear(self) -> int:
        """The gear last commanded."""
        return self.guard.gear

    def reset(self, t0: float) -> None:
        self.driver.reset(self.initial_pedal)
        self.lockup.reset()
        # the constraint set may have been replaced since construction
        self.guard = self._guard()
        self.guard.reset(self.initial_gear)
        self._pedal: float | None = None
        self._t_last: float | None = None

    def _filtered_pedal(self, t: float, throttle: float) -> float:
        tau = self.calibration.pedal_filter_s
        if self._pedal is None or self._t_last is None:
            self._pedal = throttle
        else:
            dt = max(t - self._t_last, 0.0)
            alpha = dt / (tau + dt) if tau + dt > 0 else 1.0
            self._pedal += alpha * (throttle - self._pedal)
        self._t_last = t
        return self._pedal

    def requested_gear(self, v: float, pedal: float, throttle: float) -> int:
        """The gear the shift map asks at vehicle speed ``v`` [m/s], filtered ``pedal``
        and raw ``throttle`` [1], before the guard: one gear down below the downshift
        line (as many as the lines ask on a kickdown), one up above the upshift line."""
        c, g = self.calibration, self.guard.gear
        kickdown = throttle >= c.kickdown_pedal
        p = 1.0 if kickdown else pedal
        target = g
        while target > 1 and v < c.downshift_speed(target, p):
            target -= 1
            if not kickdown:
                break  # one gear at a time but for a kickdown
        if target == g and g < len(self.ratios) and v > c.upshift_speed(g, p):
            target = g + 1
        return target

    def target_gear(self, t: float, v: float, pedal: float, throttle: float) -> int:
        """The gear the map asks and the guard grants at ``t`` [s], vehicle speed ``v``
        [m/s], filtered ``pedal`` and raw ``throttle`` [1] (the current gear when no shift
        is allowed); nothing is recorded."""
        return self.guard.permit(t, v, self.requested_gear(v, pedal, throttle))

    def _want_lockup(self, t: float, v: float, pedal: float, shifting: bool) -> bool:
        c, g = self.calibration, self.guard.gear
        if g < c.lockup_lowest_gear:
            return False
        engaged = self.lockup.engaged
        if pedal > (c.lockup_release_pedal if engaged else c.lockup_max_pedal):
            return False
        return self.guard.lockup_allowed(t, v, engaged, shifting)

    def step(self, t: float, y: Mapping[str, float]) -> Action:
        v = float(y["vehicle.v"])
        throttle, brake = self.driver.pedals(t, v)
        inputs = {"brake.command": brake, **self.engine.engine_inputs(throttle, y)}
        pedal = self._filtered_pedal(t, throttle)
        modes: dict[str, str] = {}
        previous = self.guard.gear
        target = self.target_gear(t, v, pedal, throttle)
        shifting = target != previous
        if shifting:
            modes["gearbox.gear"] = str(target)
            modes["gearbox.phase"] = "slip_up" if target > previous else "slip_down"
            self.guard.record(t, target)
        engage = self._want_lockup(t, v, pedal, shifting)
        inputs["converter.lockup_capacity"] = self.lockup.command(t, engage, y, modes)
        return Action(inputs, modes, {"gear": self.guard.gear, "lockup": self.lockup.state})
