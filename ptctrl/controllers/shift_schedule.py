"""Rule-based gear and lock-up schedules (thesis Table 3.3) with hysteresis."""

from __future__ import annotations

from dataclasses import dataclass

from ptctrl.units import m_s_to_kmh

__all__ = ["LockupSchedule", "ShiftSchedule", "schedule_modes"]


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

    def update(self, t: float, speed_mps: float) -> int | None:
        """New gear if the schedule shifts at ``t`` (else ``None``)."""
        if t - self._last_shift_t < self.min_dwell_s:
            return None
        v = m_s_to_kmh(speed_mps)
        g = self.gear
        if g <= len(self.upshift_kmh) and v > self.upshift_kmh[g - 1]:
            target = g + 1
        elif g > 1 and v < self.upshift_kmh[g - 2] - self.hysteresis_kmh:
            target = g - 1
        else:
            return None
        self.gear, self._last_shift_t = target, t
        return target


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

    def update(self, speed_mps: float, gear: int, shifting: bool) -> bool | None:
        """New engagement state if it changes (else ``None``)."""
        v = m_s_to_kmh(speed_mps)
        want = self.engaged
        if shifting or gear not in self.gears or v < self.release_kmh:
            want = False
        elif v > self.engage_kmh:
            want = True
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
