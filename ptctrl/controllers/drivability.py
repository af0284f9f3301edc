"""Drivability constraints: the one set every controller is measured against (issue 15).

:class:`DrivabilityConstraints` holds what a production calibration of a 4-speed automatic
never does — lug the engine with the converter locked, shift into a too-low or too-high
engine speed, shift again before the last shift has settled, hunt, lock up while shifting,
lock the clutch in one step — with its values from the ``[drivability]`` table of the
shipped calibration file (``ptctrl/data/params/sedan_calibration.toml``, see
:func:`calibration_values`). :func:`check_drivability` counts each kind of violation in a
closed-loop trajectory and says when it happened; the closed-loop KPIs
(:func:`ptctrl.evaluation.kpi.closed_loop_kpis`) carry the counts.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ptctrl.errors import ParameterError
from ptctrl.plant.component import Parameter
from ptctrl.plant.parameters import ParameterSet, load_parameters, packaged_parameter_file

__all__ = [
    "CALIBRATION_FILE",
    "VIOLATION_KINDS",
    "DrivabilityConstraints",
    "DrivabilityReport",
    "DrivabilityTrace",
    "calibration_sections",
    "calibration_values",
    "check_drivability",
    "split_calibration",
]

#: The shipped parameter file of the controllers' calibrations (``ptctrl/data/params``).
CALIBRATION_FILE = "sedan_calibration"

#: The kinds of violation :func:`check_drivability` counts, in report order.
VIOLATION_KINDS = (
    "lugging",
    "upshift_speed",
    "downshift_speed",
    "dwell",
    "reversal",
    "shift_rate",
    "lockup_gear",
    "lockup_engagement",
)


@functools.cache
def _shipped() -> ParameterSet:
    return load_parameters(packaged_parameter_file(CALIBRATION_FILE))


def calibration_sections() -> tuple[str, ...]:
    """Names of the tables of the shipped calibration file (``"drivability"``,
    ``"production_shift"``, ...): the first part of every calibration path."""
    return tuple(sorted({path.split(".", 1)[0] for path in _shipped()}))


def split_calibration(
    params: Mapping[str, float] | None,
) -> tuple[dict[str, float], dict[str, float]]:
    """``(plant values, calibration values)`` of a mapping of overrides by path.

    Paths whose first part names a table of the calibration file
    (:func:`calibration_sections`) are the controllers' calibration, read by
    :func:`calibration_values`; the rest are plant parameters. A run gives the plant the
    first and its controllers both.
    """
    sections = set(calibration_sections())
    plant: dict[str, float] = {}
    calibration: dict[str, float] = {}
    for key, value in dict(params or {}).items():
        (calibration if key.split(".", 1)[0] in sections else plant)[key] = float(value)
    return plant, calibration


def calibration_values(
    section: str,
    declarations: Mapping[str, Parameter],
    params: Mapping[str, float] | None = None,
) -> dict[str, float]:
    """The values of a calibration table, checked against their declarations.

    Parameters
    ----------
    section
        Table name in the shipped calibration file (``"drivability"``).
    declarations
        Declaration (unit, bounds) of every key of the table.
    params
        Overrides by path (``"drivability.min_dwell"``), in the declared SI unit; paths of
        other tables are ignored.

    Returns
    -------
    dict[str, float]
        Key → value [declared SI unit].

    Raises
    ------
    ParameterError
        A key the declarations do not know (in the file or the overrides), a key without a
        value, a value written in a unit of another quantity, or out of bounds.
    """
    shipped = _shipped()
    prefix = f"{section}."
    merged = {k: float(v) for k, v in shipped.items() if k.startswith(prefix)}
    origin = {k: shipped.origin.get(k, CALIBRATION_FILE) for k in merged}
    for key, value in dict(params or {}).items():
        if key.startswith(prefix):
            merged[key], origin[key] = float(value), "overrides"
    values: dict[str, float] = {}
    for path, value in merged.items():
        name = path[len(prefix) :]
        if name not in declarations:
            known = ", ".join(sorted(declarations))
            raise ParameterError(f"{origin[path]}: unknown key '{path}' (known: {known})")
        decl = declarations[name]
        unit = shipped.units.get(path) if origin[path] != "overrides" else None
        if unit is not None and unit != decl.unit:
            raise ParameterError(f"{origin[path]}: {path}: unit {unit}, expected {decl.unit}")
        reason = decl.check(value)
        if reason:
            raise ParameterError(f"{origin[path]}: {path}: {reason}")
        values[name] = value
    missing = sorted(set(declarations) - set(values))
    if missing:
        raise ParameterError(
            f"{CALIBRATION_FILE}: [{section}] has no value for {', '.join(missing)}"
        )
    return values


def _declare(unit: str, doc: str, **bounds: Any) -> Parameter:
    return Parameter(unit, None, doc=doc, **bounds)


_GEARS = (1, 2, 3, 4)

#: Keys of the ``[drivability]`` table.
_DECLARATIONS: dict[str, Parameter] = {
    **{
        f"w_locked_min_{g}": _declare(
            "rad/s", f"least engine speed, converter locked, gear {g}", positive=True
        )
        for g in _GEARS
    },
    "w_upshift_min": _declare("rad/s", "least engine speed after an upshift", positive=True),
    "w_downshift_max": _declare("rad/s", "largest engine speed after a downshift", positive=True),
    "min_dwell": _declare("s", "least time between two shifts", lower=0.0),
    "max_shifts_per_window": _declare("1", "most shifts within one window", positive=True),
    "shift_rate_window": _declare("s", "window of the shift rate", positive=True),
    "lockup_slip_rate_max": _declare("rad/s^2", "largest mean slip closing rate", positive=True),
}


@dataclass(frozen=True)
class DrivabilityConstraints:
    """What no controller may do to the driver: the drivability constraint set.

    The shipped values (``[drivability]`` in ``ptctrl/data/params/sedan_calibration.toml``,
    read by :meth:`default` / :meth:`from_parameters`) and why:

    - **Locked-converter engine speed** ≥ 1300 rpm in 1st/2nd, 1200 rpm in 3rd/4th. With the
      converter open the fluid coupling isolates the driveline from the engine's firing
      pulses; locked, it does not. A four-cylinder four-stroke fires at ``2·n/60``: 40 Hz at
      1200 rpm, clear of the 20–30 Hz body and mount modes that low-speed "lugging" booms
      excite, and the engine still has a torque reserve for a tip-in without a downshift.
      Production lock-up schedules of four-cylinder 4-speed automatics put the least locked
      speed at about 1100–1300 rpm (the range the issue quotes from NVH practice); the
      lower gears take the top of that range because their larger ratio passes more of the
      pulsation torque to the wheel. The thesis' idle speed (750 rpm), where the MPC and the
      DP lock today, is far below.
    - **Engine speed after an upshift** ≥ 900 rpm (1.2 × the 750 rpm idle): a shift that
      lands the engine at idle leaves it no torque to pull the car, and the idle speed
      controller then fights the driver. It is a floor, not a target: light-pedal upshift
      lines put the speed after the shift near 1000–1200 rpm.
    - **Engine speed after a downshift** ≤ 5500 rpm: the thesis engine's maps end at about
      6000 rpm; a downshift (kickdown included) keeps a 500 rpm margin to them, as a
      TCU keeps below the fuel cut-off.
    - **Dwell** ≥ 1.0 s between any two shifts, on every code path (fallbacks included):
      a shift's inertia phase and the driveline's settling (shuffle mode 2–9 Hz, a few
      periods) take about half of it; a second shift within it is felt as one jolt after
      another, and a reversal within it (4→3→4) as hunting.
    - **Shift rate** ≤ 12 shifts in any 60 s: three full launches (1→2→3→4 and back)
      per minute of stop-and-go, more than UDDS asks; gear hunting exceeds it at once.
    - **Lock-up only in an engaged gear**: the lock-up clutch is open whenever the gearbox
      is in neutral or a shift is in progress (its phase is not ``engaged``); a shift with
      the converter locked passes the shift's torque disturbance straight to the wheel.
    - **Slip-controlled engagement**: from open to locked the slip closes at ≤ 250 rad/s²
      on average (the slip before the engagement over the time to the locked clutch, at
      least one sample period). Closing the slip at the rate ``ṡ`` takes the engine-side
      inertia's torque ``J·ṡ`` (0.51 kg·m²: ≈ 130 N·m at 250 rad/s², about the engine's
      part-load torque) into the driveline; faster is a torque step at the wheel that
      excites the shuffle mode. The one slip controller every controller engages with
      (:class:`ptctrl.controllers.lockup.LockupCommand`) plans ≤ 160 rad/s²; the thesis
      schedule's one-step engagement (unguarded, ``BaselineController(guard=None)``)
      closes ~1150 rpm in 0.2 s (≈ 600 rad/s²).

    Attributes
    ----------
    w_locked_min
        Least engine speed with the converter locked, for gears 1–4 [rad/s].
    w_upshift_min
        Least engine speed at the end of an upshift [rad/s].
    w_downshift_max
        Largest engine speed at the end of a downshift [rad/s].
    min_dwell_s
        Least time between two shifts [s].
    max_shifts_per_window
        Most shifts in any window of ``shift_rate_window_s`` [1].
    shift_rate_window_s
        Window of the shift rate [s].
    lockup_slip_rate_max
        Largest mean closing rate of the slip during an engagement [rad/s²].
    """

    w_locked_min: tuple[float, float, float, float]
    w_upshift_min: float
    w_downshift_max: float
    min_dwell_s: float
    max_shifts_per_window: int
    shift_rate_window_s: float
    lockup_slip_rate_max: float

    @classmethod
    def from_parameters(cls, params: Mapping[str, float] | None = None) -> DrivabilityConstraints:
        """The constraint set of the shipped ``[drivability]`` table, with overrides.

        Parameters
        ----------
        params
            Overrides by path (``"drivability.w_locked_min_4"``, SI units); other paths are
            ignored, so a full parameter mapping may be passed.

        Raises
        ------
        ParameterError
            See :func:`calibration_values`.
        """
        v = calibration_values("drivability", _DECLARATIONS, params)
        return cls(
            w_locked_min=(
                v["w_locked_min_1"],
                v["w_locked_min_2"],
                v["w_locked_min_3"],
                v["w_locked_min_4"],
            ),
            w_upshift_min=v["w_upshift_min"],
            w_downshift_max=v["w_downshift_max"],
            min_dwell_s=v["min_dwell"],
            max_shifts_per_window=int(v["max_shifts_per_window"]),
            shift_rate_window_s=v["shift_rate_window"],
            lockup_slip_rate_max=v["lockup_slip_rate_max"],
        )

    @classmethod
    def default(cls) -> DrivabilityConstraints:
        """The shipped constraint set (:meth:`from_parameters` without overrides)."""
        return cls.from_parameters()

    def locked_min(self, gear: int) -> float:
        """Least locked-converter engine speed [rad/s] in ``gear`` (1–4)."""
        return self.w_locked_min[gear - 1]


class _Trajectory(Protocol):
    @property
    def t(self) -> np.ndarray: ...
    def __getitem__(self, name: str) -> np.ndarray: ...
    def mode(self, path: str) -> np.ndarray: ...


@dataclass(frozen=True)
class DrivabilityTrace:
    """The signals the drivability check reads, one value per sample.

    Attributes
    ----------
    t
        Sample times [s].
    gear
        Gear at each sample (``"1"`` … ``"4"``, ``"N"``).
    lockup
        Lock-up clutch state (``"open"``, ``"slip_forward"``, ``"slip_backward"``,
        ``"locked"``).
    engine_speed
        Engine speed [rad/s].
    phase
        Gearbox phase (``"engaged"``, ``"slip_up"``, ``"slip_down"``); ``None``: always
        engaged (each shift ends at the next sample).
    turbine_speed
        Converter turbine speed [rad/s] (the slip of an engagement is engine minus turbine
        speed); ``None``: every engagement counts as closing a large slip.
    """

    t: np.ndarray
    gear: np.ndarray
    lockup: np.ndarray
    engine_speed: np.ndarray
    phase: np.ndarray | None = None
    turbine_speed: np.ndarray | None = None

    @classmethod
    def from_result(cls, result: Any) -> DrivabilityTrace:
        """The trace of a :class:`~ptctrl.sim.ClosedLoopResult` or
        :class:`~ptctrl.sim.SimulationResult` of the powertrain (signal names of
        :func:`ptctrl.powertrain.build_powertrain`)."""
        res: _Trajectory = getattr(result, "result", result)
        n = len(res.t)
        modes = getattr(res, "modes", None)
        keys = set(modes[0]) if modes else set()

        def mode(path: str, fallback: str) -> np.ndarray:
            if path in keys:
                return np.asarray(res.mode(path)).astype(str)
            return np.full(n, fallback)

        names = set(getattr(res, "names", ()))
        return cls(
            t=np.asarray(res.t, float),
            gear=mode("gearbox.gear", "1"),
            lockup=mode("converter.lockup", "open"),
            engine_speed=np.asarray(res["engine.w"], float),
            phase=mode("gearbox.phase", "engaged") if "gearbox.phase" in keys else None,
            turbine_speed=(
                np.asarray(res["converter.w_t"], float) if "converter.w_t" in names else None
            ),
        )


@dataclass(frozen=True)
class DrivabilityReport:
    """Violations of a :class:`DrivabilityConstraints` in one trajectory.

    Attributes
    ----------
    counts
        Number of violations by kind (every kind of :data:`VIOLATION_KINDS`, zeros
        included): ``lugging`` (episodes of a locked converter below the gear's least
        speed), ``upshift_speed`` / ``downshift_speed`` (shifts ending below / above the
        engine speed limit), ``dwell`` (shifts within the dwell of the previous one),
        ``reversal`` (those of them that undo the previous shift: hunting), ``shift_rate``
        (shifts beyond the most allowed in the trailing window), ``lockup_gear`` (episodes
        of the clutch engaged in neutral or during a shift), ``lockup_engagement``
        (engagements that close the slip faster than the slip-controlled limit).
    times
        Time [s] of each violation by kind (the start of an episode).
    """

    counts: dict[str, int]
    times: dict[str, tuple[float, ...]] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """All violations (a reversal is also a dwell violation and counts in both)."""
        return int(sum(self.counts.values()))

    @property
    def ok(self) -> bool:
        """No violation of any kind."""
        return self.total == 0

    def to_dict(self) -> dict[str, Any]:
        return {"counts": dict(self.counts), "times": {k: list(v) for k, v in self.times.items()}}


def _episodes(mask: np.ndarray) -> np.ndarray:
    """Indices where runs of ``True`` start."""
    m = np.asarray(mask, bool)
    prev = np.concatenate(([False], m[:-1]))
    return np.flatnonzero(m & ~prev)


def _gear_numbers(gear: np.ndarray) -> np.ndarray:
    """Gear as a number (0: neutral or anything not a forward gear)."""
    out = np.zeros(len(gear), int)
    for g in _GEARS:
        out[gear == str(g)] = g
    return out


def check_drivability(
    result: Any, constraints: DrivabilityConstraints | None = None
) -> DrivabilityReport:
    """Count the violations of ``constraints`` in a closed-loop trajectory.

    Parameters
    ----------
    result
        A :class:`DrivabilityTrace`, or a closed-loop or simulation result of the powertrain
        (:meth:`DrivabilityTrace.from_result`).
    constraints
        The constraint set (default :meth:`DrivabilityConstraints.default`).

    Returns
    -------
    DrivabilityReport
        Counts and times by kind. A shift is a change between forward gears from one sample
        to the next (changes to or from neutral are not shifts); it ends at the first later
        sample whose gearbox phase is ``engaged``, where its engine speed is taken.
    """
    c = constraints or DrivabilityConstraints.default()
    tr = result if isinstance(result, DrivabilityTrace) else DrivabilityTrace.from_result(result)
    t, w = np.asarray(tr.t, float), np.asarray(tr.engine_speed, float)
    gear_s = np.asarray(tr.gear).astype(str)
    lock = np.asarray(tr.lockup).astype(str)
    gear = _gear_numbers(gear_s)
    n = len(t)
    phase = np.full(n, "engaged") if tr.phase is None else np.asarray(tr.phase).astype(str)
    engaged = phase == "engaged"
    times: dict[str, list[float]] = {k: [] for k in VIOLATION_KINDS}

    # lugging: locked converter below the gear's least engine speed
    w_min = np.array([np.inf, *c.w_locked_min])[gear]  # neutral: never locked (lockup_gear)
    lug = (lock == "locked") & (gear > 0) & (w < w_min)
    times["lugging"] = [float(t[i]) for i in _episodes(lug)]

    # shifts between forward gears
    idx = np.flatnonzero((gear[1:] != gear[:-1]) & (gear[1:] > 0) & (gear[:-1] > 0)) + 1
    direction = np.sign(gear[idx] - gear[idx - 1])
    for k, i in enumerate(int(j) for j in idx):
        later = np.flatnonzero(engaged[i:])
        end = i + int(later[0]) if later.size else n - 1
        if end == i and tr.phase is None:
            end = min(i + 1, n - 1)  # without a phase signal: the next sample
        if direction[k] > 0 and w[end] < c.w_upshift_min:
            times["upshift_speed"].append(float(t[i]))
        if direction[k] < 0 and w[end] > c.w_downshift_max:
            times["downshift_speed"].append(float(t[i]))
        if k > 0 and t[i] - t[idx[k - 1]] < c.min_dwell_s - 1e-9:
            times["dwell"].append(float(t[i]))
            if direction[k] != direction[k - 1]:
                times["reversal"].append(float(t[i]))
        recent = np.sum(t[idx[: k + 1]] > t[i] - c.shift_rate_window_s + 1e-9)
        if recent > c.max_shifts_per_window:
            times["shift_rate"].append(float(t[i]))

    # lock-up clutch engaged in neutral or while a shift is in progress
    closed = lock != "open"
    times["lockup_gear"] = [float(t[i]) for i in _episodes(closed & ((gear == 0) | ~engaged))]

    # engagements: open -> ... -> locked, closing the slip faster than the limit
    slip = np.full(n, np.inf) if tr.turbine_speed is None else w - np.asarray(tr.turbine_speed)
    for i in _episodes(closed):
        stop = np.flatnonzero(~closed[i:])
        span = int(stop[0]) if stop.size else n - i
        locked = np.flatnonzero(lock[i : i + span] == "locked")
        if not locked.size:
            continue  # released before it locked
        before = abs(slip[i - 1]) if i > 0 else abs(slip[i])
        j = i + int(locked[0])
        # at least one sample period: a small slip may lock between two samples
        period = t[min(i + 1, n - 1)] - t[i] if n > 1 else 1.0
        duration = max(t[j] - t[i], period, 1e-9)
        if before / duration > c.lockup_slip_rate_max:
            times["lockup_engagement"].append(float(t[i]))

    return DrivabilityReport(
        counts={k: len(v) for k, v in times.items()},
        times={k: tuple(v) for k, v in times.items()},
    )
