"""Study ``control-robustness``: every controller on the standard cycles and off them.

The controllers ``thesis`` and ``production`` (the two baselines), ``shift-mpc``,
``throttle-mpc``, ``dp`` and ``dp-mpc`` drive the mean-value plant at a 0.1 s sample period
on a suite of cases (issue 15, item 5). A case is data (:class:`RobustnessCase`): a trace
(a standard cycle or a segment of it, or a synthetic trace), a constant road grade, a
vehicle mass factor (the plant and the controllers' models get the same mass) and a start
time. The suite (:func:`suite`):

standard
    UDDS, HWFET, WLTC and NEDC in full.
beyond-acceleration
    A synthetic trace asking 0→100 km/h in 5 s (5.6 m/s², about twice what the car can
    do), a cruise and a stop: no controller can follow it, none may abort on it.
grade
    UDDS 15–130 s (a launch, stop-and-go, a cruise near 50 km/h, a stop) on constant
    grades of 0, ±4 and ±8 %.
mass
    The same segment with the vehicle mass −20 % and +20 %, known to the controllers.
mid-start
    60 s of UDDS, HWFET and WLTC from a time where the trace is moving (86–95 km/h): the
    car starts in the trimmed steady state there, in the gear of the controller's
    baseline schedule (:func:`~ptctrl.evaluation.runner.run_closed_loop` ``start``).

A run that raises is recorded as aborted (its row says why) and the study goes on; the
goal is none. Each row has fuel [g], fuel against ``production`` and against ``thesis``
on the same case (``100·(fuel / fuel of the reference − 1)`` [%]), tracking (speed RMS
error, distance error), shifts, jerk RMS, the drivability violations in total and by kind
(:func:`~ptctrl.controllers.drivability.check_drivability`), the throttle·brake overlap
fraction, the infeasible time, the controller's CPU time per step (p50/p99) and the CPU
time of the run. The acceptance points of the suite (no aborted run, no violation, overlap
≤ 0.1 % of the samples, no shift reversal within the dwell) are evaluated from the
measured rows. ``--quick`` runs one short representative of each kind of case with the two
baselines only (a smoke test of the pipeline, not the acceptance). The full suite runs
every controller on every case but the full standard cycles, which only the baselines
drive: the MPC and DP controllers on the four full cycles take about 25 min of CPU time
(the ``mpc-cycles`` study runs them on UDDS, HWFET and WLTC), the suite as it is about
10 min. To run them too,
``run_robustness(suite(full_cycle_controllers=CONTROLLERS))``.

Outputs: ``robustness.csv`` (every column), ``robustness.md`` (the tables and the
acceptance), ``robustness.json`` (the rows, read back by
``ptctrl report closed-loop --robustness DIR``), ``index.html`` (tables and figures),
and the figures ``fuel.png``, ``violations.png`` and ``tracking.png``.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.controllers.drivability import VIOLATION_KINDS
from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.errors import PtctrlError
from ptctrl.progress import Progress, check_interrupt, interrupt_seen
from ptctrl.study.base import Study, StudyContext, StudyOutput

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ptctrl.evaluation.kpi import MpcKpis

__all__ = [
    "BASELINES",
    "COLUMNS",
    "CONTROLLERS",
    "DT",
    "FULL_CYCLE_CONTROLLERS",
    "OVERLAP_LIMIT",
    "STUDY",
    "RobustnessCase",
    "RobustnessResult",
    "beyond_acceleration_trace",
    "run_case",
    "run_robustness",
    "suite",
]

#: Controllers (registry names) in table order.
CONTROLLERS = ("thesis", "production", "shift-mpc", "throttle-mpc", "dp", "dp-mpc")
#: The cheap controllers: the quick suite's, and the only closed loops on full cycles.
BASELINES = ("thesis", "production")
#: Controllers of the full standard cycles in :func:`suite` (the MPC and DP closed loops
#: on full cycles take minutes each: they are the ``mpc-cycles`` study's).
FULL_CYCLE_CONTROLLERS = BASELINES
#: Sample period of every controller [s].
DT = 0.1
#: Largest fraction of the samples with throttle and brake both applied (issue 15) [1].
OVERLAP_LIMIT = 1e-3
#: References of the fuel ratios: column -> controller.
REFERENCES = {"fuel_vs_production_pct": "production", "fuel_vs_thesis_pct": "thesis"}

#: Columns of the table (CSV order); ``viol_<kind>`` are the violations by kind.
COLUMNS = (
    "case",
    "kind",
    "controller",
    "trace",
    "grade_pct",
    "mass_factor",
    "start_s",
    "duration_s",
    "aborted",
    "fuel_g",
    "fuel_vs_production_pct",
    "fuel_vs_thesis_pct",
    "distance_km",
    "distance_error_pct",
    "speed_rms_error_kmh",
    "speed_max_error_kmh",
    "shifts",
    "jerk_rms_m_s3",
    "violations_total",
    *(f"viol_{k}" for k in VIOLATION_KINDS),
    "locked_margin_rpm",
    "overlap_fraction",
    "infeasible_time_s",
    "start_error_kmh",
    "cpu_step_p50_ms",
    "cpu_step_p99_ms",
    "fallbacks",
    "run_cpu_s",
    "error",
)

#: What each column holds (units), for the tables' notes and the docs.
COLUMN_NOTES = {
    "fuel_vs_production_pct": "100·(fuel_g / fuel_g of production on the same case − 1) [%]; "
    "a saving only at equal tracking (compare speed RMS and distance error)",
    "fuel_vs_thesis_pct": "100·(fuel_g / fuel_g of thesis on the same case − 1) [%]",
    "distance_error_pct": "100·(distance driven / distance of the trace − 1) [%]",
    "locked_margin_rpm": "least locked-converter engine speed above the gear's floor "
    "(negative: lugging; empty: never locked) [rpm]",
    "overlap_fraction": "fraction of the samples with throttle and brake both applied [1]",
    "infeasible_time_s": "time the trace asked more than the car could give [s]",
    "start_error_kmh": "largest speed error over the first 2 s of the run [km/h]",
    "cpu_step_p50_ms": "CPU time (process_time) of the controller step, median [ms]",
    "cpu_step_p99_ms": "CPU time of the controller step, 99th percentile [ms]",
    "run_cpu_s": "CPU time of the whole run, plant included [s]",
}


# -- cases -----------------------------------------------------------------------------
def beyond_acceleration_trace(
    accel_s: float = 5.0, cruise_s: float = 25.0, speed_kmh: float = 100.0
) -> DriveCycle:
    """A trace beyond the car's acceleration: 0→``speed_kmh`` in ``accel_s`` seconds, a
    cruise of ``cruise_s`` seconds, a stop at 2.5 m/s² and 5 s at rest.

    The default asks 5.6 m/s² for 5 s; the sedan reaches about 2.5–3 m/s² in 1st gear at
    full throttle, so every controller falls behind, whatever it does.
    """
    v = speed_kmh / 3.6
    stop_s = v / 2.5
    t = np.array([0.0, accel_s, accel_s + cruise_s, accel_s + cruise_s + stop_s])
    t = np.append(t, t[-1] + 5.0)
    speed = np.array([0.0, speed_kmh, speed_kmh, 0.0, 0.0])
    return DriveCycle.from_arrays(f"beyond-accel[0-{speed_kmh:g}km/h/{accel_s:g}s]", t, speed)


#: Synthetic traces by name (a case's ``trace`` may name one of these or a standard cycle).
SYNTHETIC: dict[str, Callable[[], DriveCycle]] = {
    "beyond-acceleration": beyond_acceleration_trace,
    "beyond-acceleration-short": lambda: beyond_acceleration_trace(cruise_s=8.0),
}


@dataclass(frozen=True)
class RobustnessCase:
    """One case of the suite.

    Attributes
    ----------
    name
        Row label (``"grade+4%"``).
    kind
        ``"standard"``, ``"beyond-acceleration"``, ``"grade"``, ``"mass"`` or
        ``"mid-start"``.
    trace
        A standard cycle (:func:`~ptctrl.cycles.load_cycle`) or a name in :data:`SYNTHETIC`.
    start_s
        Start time in the trace [s]. Where the trace moves there, the car starts in the
        trimmed steady state at the trace's speed and acceleration
        (:func:`~ptctrl.evaluation.runner.run_closed_loop` ``start``); where it is at
        rest, at a standstill.
    duration_s
        Length driven [s]; ``None``: to the end of the trace.
    grade_pct
        Constant road grade [%] (rise over run; positive uphill).
    mass_factor
        Vehicle mass over the calibrated one [1]; plant and controllers both get it.
    controllers
        Controllers run on this case (``None``: every controller of the study).
    """

    name: str
    kind: str
    trace: str
    start_s: float = 0.0
    duration_s: float | None = None
    grade_pct: float = 0.0
    mass_factor: float = 1.0
    controllers: tuple[str, ...] | None = None

    def full_trace(self) -> DriveCycle:
        """The whole trace the case is cut from."""
        return SYNTHETIC[self.trace]() if self.trace in SYNTHETIC else load_cycle(self.trace)

    def cycle(self) -> DriveCycle:
        """The trace driven: the segment from ``start_s``, re-timed to start at 0 (what
        the run and its KPIs cover)."""
        full = self.full_trace()
        if self.start_s == 0.0 and self.duration_s is None:
            return full
        duration = full.duration - self.start_s if self.duration_s is None else self.duration_s
        return full.segment(self.start_s, duration)

    def parameters(self, base: Mapping[str, float]) -> dict[str, float]:
        """``base`` (full parameter values) with the case's vehicle mass."""
        values = dict(base)
        values["vehicle.m"] = float(base["vehicle.m"]) * self.mass_factor
        return values


#: The UDDS segment of the grade and mass cases: (start, length) [s]. From 15 s: the
#: launch, stop-and-go at 25–40 km/h, a cruise near 50 km/h and the stop at 125 s.
SEGMENT = (15.0, 115.0)
#: Mid-cycle starts: (cycle, start [s]) where the trace is moving (90, 95 and 86 km/h),
#: and their length [s].
MID_STARTS = (("udds", 250.0), ("hwfet", 350.0), ("wltc", 1200.0))
MID_START_SECONDS = 60.0
#: Length of the quick suite's segments [s].
QUICK_SECONDS = 30.0


def suite(
    quick: bool = False, *, full_cycle_controllers: Sequence[str] = FULL_CYCLE_CONTROLLERS
) -> tuple[RobustnessCase, ...]:
    """The cases of the study.

    Parameters
    ----------
    quick
        One short representative of each kind (30 s segments), for tests and CI.
    full_cycle_controllers
        The controllers that drive the four full standard cycles (every controller
        drives the other cases).
    """
    if quick:
        q = QUICK_SECONDS
        return (
            RobustnessCase(f"udds[0+{q:g}s]", "standard", "udds", 0.0, q),
            RobustnessCase(
                "beyond-acceleration", "beyond-acceleration", "beyond-acceleration-short"
            ),
            RobustnessCase("grade+8%", "grade", "udds", 0.0, q, grade_pct=8.0),
            RobustnessCase("mass+20%", "mass", "udds", 0.0, q, mass_factor=1.2),
            RobustnessCase("udds@250s", "mid-start", "udds", 250.0, q),
        )
    start, length = SEGMENT
    cases = [
        RobustnessCase(name, "standard", name, controllers=tuple(full_cycle_controllers))
        for name in ("udds", "hwfet", "wltc", "nedc")
    ]
    cases.append(
        RobustnessCase("beyond-acceleration", "beyond-acceleration", "beyond-acceleration")
    )
    for grade in (0.0, 4.0, -4.0, 8.0, -8.0):
        cases.append(
            RobustnessCase(f"grade{grade:+g}%", "grade", "udds", start, length, grade_pct=grade)
        )
    for factor in (0.8, 1.2):
        label = f"mass{100 * (factor - 1):+.0f}%"
        cases.append(RobustnessCase(label, "mass", "udds", start, length, mass_factor=factor))
    for cyc, at in MID_STARTS:
        cases.append(RobustnessCase(f"{cyc}@{at:g}s", "mid-start", cyc, at, MID_START_SECONDS))
    return tuple(cases)


# -- one run ---------------------------------------------------------------------------
def _kpi_row(kpis: MpcKpis, cycle: DriveCycle) -> dict[str, Any]:
    """The table's KPI columns of one run."""
    violations = dict(kpis.drivability_violations)
    return {
        "fuel_g": kpis.fuel_g,
        "distance_km": kpis.distance_km,
        "distance_error_pct": 100.0 * (1e3 * kpis.distance_km / cycle.distance - 1.0)
        if cycle.distance > 0
        else math.nan,
        "speed_rms_error_kmh": kpis.speed_rms_error_kmh,
        "speed_max_error_kmh": kpis.speed_max_error_kmh,
        "shifts": int(kpis.shifts),
        "jerk_rms_m_s3": kpis.jerk_rms_m_s3,
        "violations_total": int(kpis.drivability_violations_total),
        **{f"viol_{k}": int(violations.get(k, 0)) for k in VIOLATION_KINDS},
        "locked_margin_rpm": kpis.locked_speed_margin_rpm,
        "overlap_fraction": kpis.pedal_overlap_fraction,
        "infeasible_time_s": kpis.infeasible_time_s,
        "cpu_step_p50_ms": kpis.step_cpu_ms["p50"],
        "cpu_step_p99_ms": kpis.step_cpu_ms["p99"],
        "fallbacks": int(kpis.fallbacks),
    }


def _case_columns(case: RobustnessCase, controller: str, cycle: DriveCycle) -> dict[str, Any]:
    return {
        "case": case.name,
        "kind": case.kind,
        "controller": controller,
        "trace": cycle.name,
        "grade_pct": case.grade_pct,
        "mass_factor": case.mass_factor,
        "start_s": case.start_s,
        "duration_s": cycle.duration,
    }


def _aborted_row(base: dict[str, Any], exc: BaseException) -> dict[str, Any]:
    row = {c: math.nan for c in COLUMNS} | base
    row["violations_total"] = math.nan
    row["aborted"] = True
    row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
    return row


def run_case(
    case: RobustnessCase,
    controller: str,
    params: Mapping[str, float] | None = None,
    *,
    dt: float = DT,
) -> tuple[dict[str, Any], Any]:
    """Run ``controller`` on ``case``: ``(table row, ClosedLoopRun or None)``.

    A run that raises gives an aborted row (``aborted`` True, ``error`` the message, every
    KPI NaN) and ``None``; a Ctrl-C is not a failed run and propagates.

    Parameters
    ----------
    case
        The case.
    controller
        Registry name (:data:`ptctrl.evaluation.registry.CONTROLLERS`).
    params
        Parameter overrides by path (the case's mass factor is applied on top).
    dt
        Controller period [s].
    """
    from ptctrl.evaluation.runner import grade_rad, run_closed_loop
    from ptctrl.powertrain import default_parameters

    cycle = case.cycle()
    base = _case_columns(case, controller, cycle)
    values = case.parameters(default_parameters(overrides=dict(params or {})))
    # from start_s: the runner's start (a trimmed state where the trace moves, a
    # standstill where it is at rest) on the whole trace, over the same segment
    from_start = case.start_s > 0.0
    start = time.process_time()
    try:
        run = run_closed_loop(
            controller,
            case.full_trace() if from_start else cycle,
            params=values,
            grade=grade_rad(case.grade_pct),
            dt=dt,
            start=case.start_s if from_start else None,
            duration=cycle.duration if from_start else None,
        )
    except Exception as exc:  # recorded as an aborted run: the study goes on
        if interrupt_seen():  # the failure a Ctrl-C caused inside a solver
            raise KeyboardInterrupt from None
        row = _aborted_row(base, exc)
        row["run_cpu_s"] = time.process_time() - start
        return row, None
    row = base | _kpi_row(run.kpis, cycle) | {"start_error_kmh": _start_error_kmh(run, cycle)}
    row.update(aborted=False, error="", run_cpu_s=time.process_time() - start)
    return row, run


#: Window after the start over which the start's speed error is taken [s] (issue 15: a
#: mid-cycle start is within 1 km/h of the trace over its first 2 s).
START_WINDOW_S = 2.0


def _start_error_kmh(run: Any, cycle: DriveCycle) -> float:
    """Largest |trace − vehicle| speed over the first :data:`START_WINDOW_S` [km/h]."""
    res = run.run.result
    first = np.asarray(res.t) <= START_WINDOW_S + 1e-9
    error = np.asarray(cycle.speed_at(res.t[first])) - np.asarray(res["vehicle.v"])[first]
    return float(3.6 * np.max(np.abs(error)))


def _with_references(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows with the fuel ratios against the references of the same case (NaN when the
    reference did not run or aborted)."""
    fuel = {(r["case"], r["controller"]): r["fuel_g"] for r in rows if not r["aborted"]}
    out = []
    for r in rows:
        r = dict(r)
        for column, ref in REFERENCES.items():
            f_ref = fuel.get((r["case"], ref), math.nan)
            r[column] = 100.0 * (r["fuel_g"] / f_ref - 1.0) if f_ref > 0 else math.nan
        out.append(r)
    return out


# -- the result ------------------------------------------------------------------------
def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass(frozen=True)
class RobustnessResult:
    """The rows of a robustness run (one per case × controller) and what they show.

    Attributes
    ----------
    rows
        One dict per run with the keys of :data:`COLUMNS`.
    cases
        The cases, in run order.
    controllers
        The controllers, in table order.
    quick
        Whether the quick suite ran (short segments: not the acceptance).
    """

    rows: tuple[dict[str, Any], ...]
    cases: tuple[RobustnessCase, ...]
    controllers: tuple[str, ...]
    quick: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)

    # -- numbers -------------------------------------------------------------------------
    def to_dataframe(self) -> pd.DataFrame:
        """One row per case × controller, the columns of :data:`COLUMNS`."""
        import pandas as pd

        return pd.DataFrame([{c: r.get(c) for c in COLUMNS} for r in self.rows])

    def row(self, case: str, controller: str) -> dict[str, Any]:
        """The row of ``controller`` on ``case``.

        Raises
        ------
        PtctrlError
            No such run.
        """
        for r in self.rows:
            if r["case"] == case and r["controller"] == controller:
                return r
        raise PtctrlError(f"robustness: no run of '{controller}' on case '{case}'")

    @property
    def aborted(self) -> list[dict[str, Any]]:
        """The rows of the runs that raised."""
        return [r for r in self.rows if r["aborted"]]

    def acceptance(self) -> dict[str, Any]:
        """The suite's acceptance points (issue 15), from the measured rows.

        Returns
        -------
        dict
            ``runs``, ``aborted_runs``, ``aborted`` (``case/controller: error``),
            ``violations_by_controller`` (total over its completed runs),
            ``reversals_total``, ``overlap_max`` (largest overlap fraction),
            ``locked_margin_min_rpm`` (least locked-converter engine speed above the
            gear's floor over the suite; NaN: never locked), ``mid_start_error_max_kmh``
            (largest speed error over the first 2 s of the mid-cycle starts) and the verdicts
            ``no_aborted_run``, ``no_violation``, ``overlap_le_limit``, ``no_reversal``.
        """
        done = [r for r in self.rows if not r["aborted"]]
        by_ctrl = {
            c: int(sum(r["violations_total"] for r in done if r["controller"] == c))
            for c in self.controllers
        }
        overlaps = [r["overlap_fraction"] for r in done]
        overlap_max = max(overlaps) if overlaps else math.nan
        reversals = int(sum(r["viol_reversal"] for r in done))
        margins = [m for r in done if math.isfinite(m := float(r["locked_margin_rpm"]))]
        starts = [r["start_error_kmh"] for r in done if r["kind"] == "mid-start"]
        return {
            "runs": len(self.rows),
            "aborted_runs": len(self.aborted),
            "aborted": {f"{r['case']}/{r['controller']}": r["error"] for r in self.aborted},
            "violations_by_controller": by_ctrl,
            "reversals_total": reversals,
            "overlap_max": overlap_max,
            "locked_margin_min_rpm": min(margins) if margins else math.nan,
            "mid_start_error_max_kmh": max(starts) if starts else math.nan,
            "no_aborted_run": not self.aborted,
            "no_violation": all(v == 0 for v in by_ctrl.values()),
            "overlap_le_limit": bool(overlap_max <= OVERLAP_LIMIT),
            "no_reversal": reversals == 0,
        }

    # -- presentation --------------------------------------------------------------------
    def table(self) -> tuple[list[str], list[list[object]]]:
        """Header and rows of the main table (one row per case × controller)."""
        header = [
            "case", "controller", "fuel [g]", "fuel vs production [%]",
            "fuel vs thesis [%]", "speed RMS [km/h]", "distance error [%]", "shifts",
            "jerk RMS [m/s³]", "violations", "locked margin [rpm]", "overlap [%]",
            "infeasible [s]", "start error 2 s [km/h]",
            "CPU/step p50 [ms]", "CPU/step p99 [ms]", "aborted",
        ]  # fmt: skip
        rows: list[list[object]] = []
        for r in self.rows:
            if r["aborted"]:
                rows.append([r["case"], r["controller"], *["—"] * 14, "yes: " + r["error"]])
                continue
            rows.append([
                r["case"], r["controller"], r["fuel_g"], r["fuel_vs_production_pct"],
                r["fuel_vs_thesis_pct"], r["speed_rms_error_kmh"], r["distance_error_pct"],
                r["shifts"], r["jerk_rms_m_s3"], r["violations_total"],
                r["locked_margin_rpm"], 100.0 * r["overlap_fraction"], r["infeasible_time_s"],
                r["start_error_kmh"], r["cpu_step_p50_ms"], r["cpu_step_p99_ms"], "no",
            ])  # fmt: skip
        return header, rows

    def violation_table(self) -> tuple[list[str], list[list[object]]]:
        """Drivability violations by kind per controller, summed over its completed runs."""
        header = ["controller", "runs", "aborted", *VIOLATION_KINDS, "total"]
        rows: list[list[object]] = []
        for c in self.controllers:
            mine = [r for r in self.rows if r["controller"] == c]
            done = [r for r in mine if not r["aborted"]]
            counts = [int(sum(r[f"viol_{k}"] for r in done)) for k in VIOLATION_KINDS]
            rows.append([c, len(mine), len(mine) - len(done), *counts, sum(counts)])
        return header, rows

    def findings(self) -> list[str]:
        """The acceptance points in words, measured values included."""
        a = self.acceptance()
        aborted = "; ".join(f"{k} ({v})" for k, v in a["aborted"].items())
        violations = ", ".join(f"{c} {n}" for c, n in a["violations_by_controller"].items())
        overlap = f"{100 * a['overlap_max']:.3f} % of the samples (limit {100 * OVERLAP_LIMIT:g} %)"
        margin = a["locked_margin_min_rpm"]
        lines = [
            f"{a['runs']} runs, {a['aborted_runs']} aborted" + (f": {aborted}" if aborted else ""),
            f"drivability violations: {violations}",
            f"shift reversals within the dwell: {a['reversals_total']}",
            f"largest throttle·brake overlap: {overlap}",
            "least locked-converter engine speed above the gear's floor: "
            + (f"{margin:+.0f} rpm" if math.isfinite(margin) else "never locked"),
        ]
        if math.isfinite(a["mid_start_error_max_kmh"]):
            lines.append(
                "largest speed error over the first 2 s of a mid-cycle start: "
                f"{a['mid_start_error_max_kmh']:.2f} km/h"
            )
        if self.quick:
            lines.append("quick suite: short segments and the baselines only, not the acceptance")
        return lines + list(self.notes)

    def _values(self, key: str) -> np.ndarray:
        """``key`` as a (case, controller) array; NaN where a run is missing or aborted."""
        names = [c.name for c in self.cases]
        out = np.full((len(names), len(self.controllers)), np.nan)
        for r in self.rows:
            if r["aborted"] or r["case"] not in names or r["controller"] not in self.controllers:
                continue
            value = r.get(key)
            out[names.index(r["case"]), self.controllers.index(r["controller"])] = (
                math.nan if value is None else float(value)
            )
        return out

    def _aborted_mask(self) -> np.ndarray:
        names = [c.name for c in self.cases]
        mask = np.zeros((len(names), len(self.controllers)), bool)
        for r in self.aborted:
            if r["case"] in names and r["controller"] in self.controllers:
                mask[names.index(r["case"]), self.controllers.index(r["controller"])] = True
        return mask

    def _grouped_bars(self, ax: Any, values: np.ndarray, skip: Iterable[str] = ()) -> None:
        names = [c.name for c in self.cases]
        shown = [c for c in self.controllers if c not in set(skip)]
        width = 0.8 / max(len(shown), 1)
        aborted = self._aborted_mask()
        x = np.arange(len(names))
        for i, c in enumerate(shown):
            j = self.controllers.index(c)
            xs = x - 0.4 + (i + 0.5) * width
            ax.bar(xs, np.nan_to_num(values[:, j]), width, label=c, color=f"C{j}")
            if aborted[:, j].any():
                ax.plot(xs[aborted[:, j]], np.zeros(int(aborted[:, j].sum())), "kx", ms=7)
        ax.set_xticks(x, names, rotation=40, ha="right", fontsize=8)
        ax.grid(True, axis="y", alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.6)

    def plot(self, kind: str = "fuel") -> Figure:
        """A figure of the table.

        Parameters
        ----------
        kind
            ``"fuel"``: fuel against ``production`` per case, one bar per controller;
            ``"violations"``: violations per case × controller (numbers in the cells) and
            by kind per controller; ``"tracking"``: speed RMS error and distance error per
            case. Aborted runs are marked ✕ (fuel, tracking) or "abort" (violations).

        Raises
        ------
        PtctrlError
            Unknown ``kind``.
        """
        import matplotlib.pyplot as plt

        if kind == "fuel":
            fig, ax = plt.subplots(figsize=(11, 4.6))
            self._grouped_bars(ax, self._values("fuel_vs_production_pct"), skip=("production",))
            ax.set_ylabel("fuel vs production on the same case [%]")
            ax.set_title("fuel against production (negative: less fuel); ✕ aborted run")
            ax.legend(fontsize=8, ncol=3, loc="best")
        elif kind == "violations":
            fig, ax = plt.subplots(1, 2, figsize=(13, 5.0), width_ratios=(1.4, 1.0))
            total = self._values("violations_total")
            aborted = self._aborted_mask()
            cmap = plt.get_cmap("Reds").with_extremes(bad="0.85")  # grey: not run
            ax[0].imshow(np.ma.masked_invalid(total), cmap=cmap, aspect="auto", vmin=0.0,
                         vmax=max(1.0, float(np.nanmax(total, initial=0.0))))  # fmt: skip
            for (i, j), v in np.ndenumerate(total):
                text = "abort" if aborted[i, j] else ("" if np.isnan(v) else f"{v:.0f}")
                ax[0].text(j, i, text, ha="center", va="center", fontsize=7)
            ax[0].set_xticks(range(len(self.controllers)), self.controllers, rotation=30,
                             ha="right", fontsize=8)  # fmt: skip
            ax[0].set_yticks(range(len(self.cases)), [c.name for c in self.cases], fontsize=8)
            ax[0].set_xlabel("controller")
            ax[0].set_ylabel("case")
            ax[0].set_title("drivability violations per run (grey: not run)")
            _, rows = self.violation_table()
            bottom = np.zeros(len(rows))
            for k, kind_name in enumerate(VIOLATION_KINDS):
                counts = np.array([float(r[3 + k]) for r in rows])  # type: ignore[arg-type]
                ax[1].bar(range(len(rows)), counts, bottom=bottom, label=kind_name)
                bottom += counts
            ax[1].set_xticks(range(len(rows)), [str(r[0]) for r in rows], rotation=30,
                             ha="right", fontsize=8)  # fmt: skip
            ax[1].set_ylim(0.0, max(1.0, 1.1 * float(bottom.max(initial=0.0))))
            ax[1].set_ylabel("violations over the suite [count]")
            ax[1].set_title("by kind")
            ax[1].legend(fontsize=7)
            ax[1].grid(True, axis="y", alpha=0.3)
        elif kind == "tracking":
            fig, ax = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
            self._grouped_bars(ax[0], self._values("speed_rms_error_kmh"))
            ax[0].set_ylabel("speed RMS error [km/h]")
            ax[0].set_yscale("symlog", linthresh=1.0)
            ax[0].legend(fontsize=8, ncol=3)
            self._grouped_bars(ax[1], self._values("distance_error_pct"))
            ax[1].set_ylabel("distance error [%]")
            ax[0].set_title("tracking (✕ aborted run)")
        else:
            raise PtctrlError(
                f"robustness plot: unknown kind '{kind}'; known: fuel, violations, tracking"
            )
        fig.tight_layout()
        return fig

    def figures(self) -> list[tuple[Figure, str]]:
        """The study's figures with their captions (the report embeds them)."""
        return [
            (self.plot("fuel"), "Fuel of each controller against production on the same "
             "case: 100·(fuel / fuel of production − 1). Negative: it used less fuel."),
            (self.plot("violations"), "Drivability violations (check_drivability against "
             "the shipped constraint set) per run, and by kind summed over the suite."),
            (self.plot("tracking"), "Speed RMS error (symmetric log axis) and distance "
             "error against the trace, per case."),
        ]  # fmt: skip

    # -- files ---------------------------------------------------------------------------
    def markdown(self) -> str:
        """The tables and the acceptance as Markdown."""

        def md(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
            lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
            return "\n".join(lines) + "\n"

        notes = "".join(f"- `{k}`: {v}\n" for k, v in COLUMN_NOTES.items())
        return (
            "# control-robustness\n\n"
            + "".join(f"- {line}\n" for line in self.findings())
            + "\n## Runs\n\n"
            + md(*self.table())
            + "\n## Drivability violations by kind\n\n"
            + md(*self.violation_table())
            + "\n## Columns\n\n"
            + notes
        )

    def write_csv(self, path: Path) -> Path:
        """Every column of every row (``COLUMNS``)."""
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(COLUMNS), extrasaction="ignore")
            w.writeheader()
            for r in self.rows:
                w.writerow({c: r.get(c, "") for c in COLUMNS})
        return path

    def to_json(self) -> dict[str, Any]:
        """JSON-able form (non-finite numbers as ``None``); :meth:`from_json` reads it."""
        return {
            "quick": self.quick,
            "controllers": list(self.controllers),
            "cases": [asdict(c) for c in self.cases],
            "rows": [{k: _finite_or_none(v) for k, v in r.items()} for r in self.rows],
            "notes": list(self.notes),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RobustnessResult:
        """The result written by :meth:`to_json`."""
        cases = []
        for c in data["cases"]:
            only = c.get("controllers")
            cases.append(RobustnessCase(**{**c, "controllers": tuple(only) if only else None}))
        rows = tuple(
            {k: (math.nan if v is None and k != "error" else v) for k, v in r.items()}
            for r in data["rows"]
        )
        return cls(rows, tuple(cases), tuple(data["controllers"]), bool(data.get("quick", False)),
                   tuple(data.get("notes", ())))  # fmt: skip

    @classmethod
    def load(cls, folder: Path | str) -> RobustnessResult:
        """The result in a study folder (its ``robustness.json``).

        Raises
        ------
        PtctrlError
            No readable ``robustness.json`` in ``folder``.
        """
        path = Path(folder) / "robustness.json"
        try:
            data = json.loads(path.read_text())
            return cls.from_json(data)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise PtctrlError(
                f"--robustness {folder}: no control-robustness result there ({path}: {exc}); "
                "run 'ptctrl study run control-robustness --out DIR' first"
            ) from None


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "n/a"
        if abs(v) < 1e-9:  # round-off of a quantity of order 1 (an error of 1e-17 km/h)
            return "0"
        return f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"
    return str(v)


# -- the run ---------------------------------------------------------------------------
def run_robustness(
    cases: Sequence[RobustnessCase],
    controllers: Sequence[str] = CONTROLLERS,
    params: Mapping[str, float] | None = None,
    *,
    quick: bool = False,
    dt: float = DT,
    progress: Callable[[str], object] | None = None,
    on_run: Callable[[RobustnessCase, str, dict[str, Any], Any], object] | None = None,
) -> RobustnessResult:
    """Run every controller on every case (a case's own ``controllers`` restrict it).

    Parameters
    ----------
    cases
        The cases (:func:`suite`).
    controllers
        Registry names, in table order.
    params
        Parameter overrides by path.
    quick
        Marks the result as a quick (not acceptance) run.
    dt
        Controller period [s].
    progress
        Called with one line per finished run.
    on_run
        Called as ``on_run(case, controller, row, run)`` after each run (``run``: the
        :class:`~ptctrl.evaluation.runner.ClosedLoopRun`, ``None`` if it aborted); the
        result keeps the rows only, not the trajectories.

    Returns
    -------
    RobustnessResult
        One row per run; aborted runs are rows too. Ctrl-C stops the run
        (:class:`KeyboardInterrupt`).
    """
    plan = [
        (case, c)
        for case in cases
        for c in controllers
        if case.controllers is None or c in case.controllers
    ]
    say = progress or (lambda _m: None)
    rows: list[dict[str, Any]] = []
    with Progress(len(plan), "control-robustness", unit="runs") as bar:
        for k, (case, name) in enumerate(plan):
            row, run = run_case(case, name, params, dt=dt)
            rows.append(row)
            if on_run is not None:
                on_run(case, name, row, run)
            check_interrupt()
            bar.update(k + 1)
            if row["aborted"]:
                say(f"{case.name} {name}: ABORTED ({row['error']})")
            else:
                say(
                    f"{case.name} {name}: {row['fuel_g']:.1f} g, RMS "
                    f"{row['speed_rms_error_kmh']:.2f} km/h, {row['shifts']} shifts, "
                    f"{row['violations_total']} violations, CPU {row['run_cpu_s']:.1f} s"
                )
    return RobustnessResult(
        tuple(_with_references(rows)), tuple(cases), tuple(controllers), quick=quick
    )


def _run(ctx: StudyContext) -> StudyOutput:
    from ptctrl.reports.closed_loop_report import write_robustness_report

    controllers = BASELINES if ctx.quick else CONTROLLERS
    result = run_robustness(
        suite(ctx.quick), controllers, ctx.params, quick=ctx.quick, progress=ctx.progress
    )
    files = [
        result.write_csv(ctx.path("robustness.csv")),
        ctx.path("robustness.md"),
        ctx.save_json(result.to_json(), "robustness.json"),
    ]
    ctx.path("robustness.md").write_text(result.markdown())
    for kind in ("fuel", "violations", "tracking"):
        files.append(ctx.save_figure(result.plot(kind), f"{kind}.png"))
    summary = {
        "acceptance": result.acceptance(),
        "quick": ctx.quick,
        "rows": result.to_json()["rows"],
    }
    files.append(ctx.save_json(summary, "summary.json"))
    files.append(write_robustness_report(result, ctx.out))
    for line in result.findings():
        ctx.progress(line)
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="control-robustness",
    title="Every controller on the standard cycles, grades, masses, an impossible trace "
    "and mid-cycle starts",
    reproduces="issue 15 item 5: aborted runs, drivability violations, pedal overlap, "
    "fuel against production and thesis",
    run=_run,
)
