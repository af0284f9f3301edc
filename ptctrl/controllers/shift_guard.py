"""The drivability constraints enforced at run time: one gate for every gear and lock-up
request.

:func:`~ptctrl.controllers.drivability.check_drivability` counts violations after a run;
:class:`ShiftGuard` keeps them from happening. Every controller — the thesis and
production baselines, the DP replay, the shift MPC on every code path, its fallbacks
included — asks the guard before it commands a shift or a lock-up engagement, so one
object owns the rules:

- **dwell**: no shift within ``min_dwell_s`` of the last one (a reversal within
  ``reversal_dwell_s``, at least the dwell);
- **shift rate**: no shift beyond ``max_shifts_per_window`` in the trailing window;
- **engine speed after a shift**: an upshift only if the turbine speed in the new gear
  (the engine speed the shift lands at, the converter open) clears ``w_upshift_min`` plus
  ``upshift_margin``; a downshift only if it stays below ``w_downshift_max`` minus
  ``downshift_margin``;
- **lock-up**: engaged only in a gear that is engaged (not within ``lockup_settle_s`` of a
  shift, not while one is requested) and with the locked engine speed — the turbine
  speed — above the gear's least locked speed plus ``lockup_engage_margin``; an engaged
  clutch is released below the least locked speed plus ``lockup_release_margin`` (the
  margin covers the speed lost over one sample in a braking, so the clutch is open before
  the floor is crossed).

The turbine speed is predicted from the vehicle speed and the overall ratios (gear ×
final drive / rolling radius): exact for a rigid driveline, and what a TCU computes from
its output-shaft speed sensor.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ptctrl.controllers.drivability import DrivabilityConstraints
from ptctrl.plant.component import Component
from ptctrl.plant.driveline import AutomaticGearbox, Tire
from ptctrl.plant.library import IdealGear

__all__ = ["ShiftGuard", "overall_ratios"]

_GEARS = (1, 2, 3, 4)


def _declared(params: Mapping[str, float], path: str, cls: type[Component]) -> float:
    """The value of ``path`` in ``params``, else its declaration's default."""
    if path in params:
        return float(params[path])
    return cls.parameter_declarations()[path.split(".", 1)[1]].required_default()


def overall_ratios(params: Mapping[str, float]) -> tuple[float, ...]:
    """Turbine speed per vehicle speed in gears 1–4 [rad/s per m/s]: gear ratio × final
    drive / rolling radius (``gearbox.ratio_k``, ``final_drive.ratio``, ``tire.r`` of
    ``params``, or their declared defaults)."""
    final = _declared(params, "final_drive.ratio", IdealGear)
    radius = _declared(params, "tire.r", Tire)
    return tuple(
        _declared(params, f"gearbox.ratio_{g}", AutomaticGearbox) * final / radius for g in _GEARS
    )


@dataclass
class ShiftGuard:
    """Gate of gear and lock-up requests under a :class:`DrivabilityConstraints`.

    Parameters
    ----------
    ratios
        Turbine speed per vehicle speed in gears 1–4 [rad/s per m/s]
        (:func:`ptctrl.controllers.production.overall_ratios`).
    constraints
        The constraint set (default: the shipped one).
    upshift_margin, downshift_margin
        Margins kept inside the engine-speed limits after a shift [rad/s].
    reversal_dwell_s
        Least time before a shift that reverses the last one [s] (at least the dwell).
    lockup_settle_s
        Least time between a shift and a lock-up engagement [s].
    lockup_engage_margin, lockup_release_margin
        Engage above, release below the gear's least locked speed plus these [rad/s].

    Attributes
    ----------
    gear
        The gear last recorded (:meth:`record`).
    shifts
        ``(time, direction)`` of every recorded shift.
    """

    ratios: tuple[float, ...]
    constraints: DrivabilityConstraints = field(default_factory=DrivabilityConstraints.default)
    upshift_margin: float = 0.0
    downshift_margin: float = 0.0
    reversal_dwell_s: float = 0.0
    lockup_settle_s: float = 0.8
    lockup_engage_margin: float = 20.0
    lockup_release_margin: float = 10.0
    gear: int = 1
    shifts: list[tuple[float, int]] = field(default_factory=list)

    @classmethod
    def from_parameters(
        cls,
        params: Mapping[str, float],
        constraints: DrivabilityConstraints | None = None,
        **settings: Any,
    ) -> ShiftGuard:
        """The guard of the car of ``params`` (powertrain parameters by path: its overall
        ratios, :func:`overall_ratios`); ``constraints`` default to the shipped set with the
        ``drivability.`` paths of ``params`` as overrides; ``settings`` are the margins and
        dwells of the class."""
        return cls(
            overall_ratios(params),
            constraints or DrivabilityConstraints.from_parameters(params),
            **settings,
        )

    def reset(self, gear: int = 1) -> None:
        """Forget the shifts; start in ``gear``."""
        self.gear, self.shifts = int(gear), []

    @property
    def n_gears(self) -> int:
        return len(self.ratios)

    @property
    def last_shift_time(self) -> float:
        """Time of the last recorded shift [s] (``-inf`` before the first)."""
        return self.shifts[-1][0] if self.shifts else float("-inf")

    def turbine_speed(self, v: float, gear: int) -> float:
        """Turbine speed [rad/s] at vehicle speed ``v`` [m/s] in ``gear``."""
        return self.ratios[gear - 1] * max(float(v), 0.0)

    def may_shift(self, t: float, direction: int = 0) -> bool:
        """Whether a shift (``direction`` +1 up, −1 down, 0 either) is allowed at ``t``
        [s] by the dwell, the reversal dwell and the shift rate."""
        c = self.constraints
        if self.shifts:
            t_last, d_last = self.shifts[-1]
            if t - t_last < c.min_dwell_s - 1e-9:
                return False
            reverses = direction != 0 and direction != d_last
            if reverses and t - t_last < self.reversal_dwell_s - 1e-9:
                return False
        window = sum(1 for s, _ in self.shifts if s > t - c.shift_rate_window_s + 1e-9)
        return window + 1 <= c.max_shifts_per_window

    def speed_allows(self, v: float, gear: int) -> bool:
        """Whether a shift from the current gear to ``gear`` lands within the engine-speed
        limits at vehicle speed ``v`` [m/s] (always true for the current gear)."""
        if gear == self.gear:
            return True
        c, w = self.constraints, self.turbine_speed(v, gear)
        if gear > self.gear:
            return w >= c.w_upshift_min + self.upshift_margin
        return w <= c.w_downshift_max - self.downshift_margin

    def allowed_gears(self, t: float, v: float) -> tuple[int, ...]:
        """Gears the guard would grant at ``t`` [s] and ``v`` [m/s] (the current gear
        always among them)."""
        return tuple(g for g in range(1, self.n_gears + 1) if self.permit(t, v, g) == g)

    def permit(self, t: float, v: float, request: int) -> int:
        """The gear to command at ``t`` [s] for the request ``request``: the request if
        every rule allows it, else the allowed gear nearest to it on the way from the
        current gear (a kickdown by two gears that would over-rev lands one gear down),
        else the current gear. Pure: nothing is recorded (:meth:`record`)."""
        request = int(min(max(request, 1), self.n_gears))
        if request == self.gear:
            return self.gear
        direction = 1 if request > self.gear else -1
        if not self.may_shift(t, direction):
            return self.gear
        for g in range(request, self.gear, -direction):
            if self.speed_allows(v, g):
                return g
        return self.gear

    def record(self, t: float, gear: int) -> None:
        """Note that ``gear`` was commanded at ``t`` [s] (nothing if it is the current)."""
        gear = int(gear)
        if gear != self.gear:
            self.shifts.append((float(t), 1 if gear > self.gear else -1))
            self.gear = gear

    def lockup_allowed(self, t: float, v: float, engaged: bool, shifting: bool = False) -> bool:
        """Whether the lock-up clutch may be (or stay) engaged at ``t`` [s] and ``v``
        [m/s] in the current gear.

        Parameters
        ----------
        engaged
            The clutch carries torque now (the release margin applies, not the engage
            margin).
        shifting
            A shift is requested or in progress this sample.
        """
        if shifting or t - self.last_shift_time < self.lockup_settle_s:
            return False
        floor = self.constraints.locked_min(self.gear)
        margin = self.lockup_release_margin if engaged else self.lockup_engage_margin
        return self.turbine_speed(v, self.gear) > floor + margin
