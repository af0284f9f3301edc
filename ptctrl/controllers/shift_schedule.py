"""Rule-based gear and lock-up schedules (thesis Table 3.3) with hysteresis.

The schedules say what the table asks; :class:`GuardedSchedules` is how a controller
uses them: every gear and lock-up request passes the drivability gate
(:class:`~ptctrl.controllers.shift_guard.ShiftGuard`) and the clutch engages by slip control
(:class:`~ptctrl.controllers.lockup.LockupCommand`). :func:`schedule_modes` is the
schedules without either (the one-step engagement of the thesis), kept for the open-loop
experiments and for a controller built without the constraint set.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ptctrl.controllers.lockup import LockupCommand
from ptctrl.controllers.shift_guard import ShiftGuard
from ptctrl.units import m_s_to_kmh

__all__ = ["GuardedSchedules", "LockupSchedule", "ShiftSchedule", "schedule_modes"]


@dataclass
class ShiftSchedule:
    """Gear from vehicle speed: Table 3.3 thresholds for upshifts, lower ones for downshifts.

    Table 3.3 gives gear 1 below 15 km/h, 2 up to 30, 3 up to 50 and 4 above. Used as they
    are, a car cruising at 30 km/h would hunt between 2 and 3; so upshifts happen at the
    table's thresholds and downshifts ``hysteresis_kmh`` lower, and no shift follows
    another within ``min_dwell_s``. (The table's engine-speed column, ``n <= 1000 rpm`` in
    first gear, is implied: below 15 km/h the engine runs near idle in first.)

    Attributes
    ----------
    upshift_kmh
        Speeds [km/h] above which gear k+1 is selected from gear k.
    hysteresis_kmh
        How far below the upshift speed the downshift happens [km/h].
    min_dwell_s
        Least time between two shifts [s].
    """

    upshift_kmh: tuple[float, ...] = (15.0, 30.0, 50.0)
    hysteresis_kmh: float = 5.0
    min_dwell_s: float = 1.5
    gear: int = 1
    _last_shift_t: float = -1e9

    def reset(self, gear: int = 1) -> None:
        self.gear, self._last_shift_t = gear, -1e9

    def request(self, t: float, speed_mps: float) -> int:
        """The gear the table asks at ``t`` [s] and ``speed_mps`` [m/s] (the current gear
        within ``min_dwell_s`` of the last shift); nothing changes (:meth:`commit`)."""
        if t - self._last_shift_t < self.min_dwell_s:
            return self.gear
        v = m_s_to_kmh(speed_mps)
        g = self.gear
        if g <= len(self.upshift_kmh) and v > self.upshift_kmh[g - 1]:
            return g + 1
        if g > 1 and v < self.upshift_kmh[g - 2] - self.hysteresis_kmh:
            return g - 1
        return g

    def commit(self, t: float, gear: int) -> None:
        """Note that ``gear`` was commanded at ``t`` [s] (nothing if it is the current)."""
        if gear != self.gear:
            self.gear, self._last_shift_t = int(gear), t

    def update(self, t: float, speed_mps: float) -> int | None:
        """New gear if the schedule shifts at ``t`` (else ``None``), unguarded."""
        target = self.request(t, speed_mps)
        if target == self.gear:
            return None
        self.commit(t, target)
        return target

    def gear_at(self, speed_mps: float) -> int:
        """The table's gear at a steady ``speed_mps`` [m/s] reached by accelerating
        (above every upshift speed it passed): the start gear of a mid-cycle start."""
        v = m_s_to_kmh(speed_mps)
        return 1 + sum(1 for up in self.upshift_kmh if v > up)


@dataclass
class LockupSchedule:
    """Lock-up clutch engaged in the top gears above a speed, released below another.

    The thesis locks up in gears 3 and 4; engaging only above ``engage_kmh`` (and releasing
    below ``release_kmh`` or on any shift) keeps the engine out of lugging.
    """

    gears: tuple[int, ...] = (3, 4)
    engage_kmh: float = 55.0
    release_kmh: float = 48.0
    capacity: float = 400.0
    engaged: bool = False

    def reset(self) -> None:
        self.engaged = False

    def wants(self, speed_mps: float, gear: int, shifting: bool, engaged: bool) -> bool:
        """Whether the schedule asks for the clutch engaged at ``speed_mps`` [m/s] in
        ``gear`` (``engaged``: it is now, so the release speed applies); pure."""
        v = m_s_to_kmh(speed_mps)
        if shifting or gear not in self.gears or v < self.release_kmh:
            return False
        return v > self.engage_kmh or engaged

    def update(self, speed_mps: float, gear: int, shifting: bool) -> bool | None:
        """New engagement state if it changes (else ``None``)."""
        want = self.wants(speed_mps, gear, shifting, self.engaged)
        if want == self.engaged:
            return None
        self.engaged = want
        return want


def schedule_modes(
    shift: ShiftSchedule,
    lockup: LockupSchedule | None,
    t: float,
    speed_mps: float,
    last_shift_t: float,
) -> tuple[dict[str, str], float]:
    """Powertrain mode changes the gear and lock-up schedules make at ``t``.

    A shift commands ``gearbox.gear`` and the slipping phase in its direction
    (``slip_up``/``slip_down``); the lock-up schedule sees the gear after the shift and
    counts the second after the last shift as shifting (it releases then).

    Parameters
    ----------
    shift, lockup
        The schedules (updated in place); ``lockup`` None for an open converter.
    t, speed_mps
        Time [s] and vehicle speed [m/s].
    last_shift_t
        Time of the last shift [s] (``-1e9`` before any).

    Returns
    -------
    modes, last_shift_t
        ``{"gearbox.gear", "gearbox.phase", "converter.lockup"}`` entries that change, and
        the time of the last shift including one at ``t``.
    """
    modes: dict[str, str] = {}
    previous = shift.gear
    gear = shift.update(t, speed_mps)
    if gear is not None:
        modes["gearbox.gear"] = str(gear)
        modes["gearbox.phase"] = "slip_up" if gear > previous else "slip_down"
        last_shift_t = t
    if lockup is not None:
        engage = lockup.update(speed_mps, shift.gear, shifting=t - last_shift_t < 1.0)
        if engage is not None:
            modes["converter.lockup"] = "slip_forward" if engage else "open"
    return modes, last_shift_t


@dataclass
class GuardedSchedules:
    """The thesis' gear and lock-up schedules within the drivability constraints.

    Every sample the shift schedule's request goes through ``guard``
    (:meth:`~ptctrl.controllers.shift_guard.ShiftGuard.permit`, then ``record``): no shift
    within the constraint set's dwell or beyond its shift rate, none into an engine speed
    outside its limits (the table's 1→2 at 15 km/h lands the turbine at ~770 rpm, below
    the 900 rpm floor, so it waits until ~17.5 km/h). The lock-up schedule's request is
    granted only where
    :meth:`~ptctrl.controllers.shift_guard.ShiftGuard.lockup_allowed` (an engaged gear,
    not just after a shift, the locked engine speed above the gear's floor), and the
    clutch closes by slip control (``command``) instead of in one step.

    Attributes
    ----------
    shift
        The shift schedule (its thresholds and its own dwell).
    lockup
        The lock-up schedule (``None``: converter open throughout).
    guard
        The drivability gate (its gear is the commanded gear).
    command
        The slip-controlled lock-up.
    """

    shift: ShiftSchedule
    lockup: LockupSchedule | None
    guard: ShiftGuard
    command: LockupCommand = field(default_factory=LockupCommand)

    def reset(self, gear: int = 1) -> None:
        """Start in ``gear`` with the converter open."""
        self.shift.reset(gear)
        self.guard.reset(gear)
        self.command.reset()
        if self.lockup is not None:
            self.lockup.reset()

    @property
    def gear(self) -> int:
        """The gear last commanded."""
        return self.guard.gear

    def step(
        self, t: float, speed_mps: float, y: Mapping[str, float]
    ) -> tuple[dict[str, str], float]:
        """Mode commands and the lock-up capacity input [N·m] at ``t`` [s].

        Parameters
        ----------
        speed_mps
            Vehicle speed [m/s].
        y
            Measurements, :attr:`LockupCommand.measurements` among them.
        """
        modes: dict[str, str] = {}
        previous = self.guard.gear
        gear = self.guard.permit(t, speed_mps, self.shift.request(t, speed_mps))
        shifting = gear != previous
        if shifting:
            modes["gearbox.gear"] = str(gear)
            modes["gearbox.phase"] = "slip_up" if gear > previous else "slip_down"
            self.guard.record(t, gear)
            self.shift.commit(t, gear)
        if self.lockup is None:
            return modes, 0.0
        engaged = self.command.engaged
        want = self.lockup.wants(speed_mps, gear, shifting, engaged) and (
            self.guard.lockup_allowed(t, speed_mps, engaged, shifting)
        )
        self.lockup.engaged = want
        return modes, self.command.command(t, want, y, modes)
