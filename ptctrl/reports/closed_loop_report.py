"""Closed-loop report: KPI table, drivability, trajectories, input chatter and step times.

:func:`write_closed_loop_report` writes ``index.html`` (self-contained) and ``kpis.json``
(every KPI of the table, the step-time percentiles the page shows, the drivability
violations by kind with their times and the throttle spikes it lists) for runs of several
controllers on one cycle; given a robustness result (the ``control-robustness`` study,
:class:`RobustnessView`) it adds the study's tables and figures.
:func:`write_robustness_report` writes the robustness section alone (the study's own
``index.html``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ptctrl.controllers.drivability import (
    VIOLATION_KINDS,
    DrivabilityConstraints,
    DrivabilityReport,
    check_drivability,
)
from ptctrl.evaluation.kpi import MpcKpis
from ptctrl.reports.html import HtmlPage
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

__all__ = [
    "SPIKE_STEP",
    "ClosedLoopRunLike",
    "RobustnessView",
    "add_robustness_section",
    "drivability_rows",
    "input_spikes",
    "spike_clusters",
    "step_time_percentiles_ms",
    "write_closed_loop_report",
    "write_robustness_report",
]


class ClosedLoopRunLike(Protocol):
    """A run the report shows: :class:`~ptctrl.evaluation.runner.ClosedLoopRun` or
    :class:`~ptctrl.powertrain.runs.CycleRun` (its cycle, closed-loop result and KPIs)."""

    @property
    def cycle(self) -> Any: ...
    @property
    def run(self) -> Any: ...
    @property
    def kpis(self) -> Any: ...


class SensedRunLike(ClosedLoopRunLike, Protocol):
    """A run on sensors (:class:`~ptctrl.evaluation.runner.ClosedLoopRun` with
    ``sensors=``): its estimator's errors and the estimates against the truth."""

    def estimation_errors(self, settle_s: float | None = None) -> Any: ...
    def plot_estimates(self, mass_factor: float | None = None) -> Figure: ...
    @property
    def mass_factor(self) -> float: ...


class RobustnessView(Protocol):
    """What the report shows of a robustness study
    (:class:`ptctrl.study.control_robustness.RobustnessResult`)."""

    @property
    def quick(self) -> bool: ...
    def findings(self) -> list[str]: ...
    def table(self) -> tuple[list[str], list[list[object]]]: ...
    def violation_table(self) -> tuple[list[str], list[list[object]]]: ...
    def figures(self) -> list[tuple[Figure, str]]: ...


_KPI_ROWS = (
    ("fuel_l_per_100km", "fuel [L/100 km]"),
    ("fuel_g", "fuel [g]"),
    ("speed_rms_error_kmh", "speed RMS error [km/h]"),
    ("speed_max_error_kmh", "speed max error [km/h]"),
    ("within_2kmh_fraction", "time within ±2 km/h [1]"),
    ("jerk_rms_m_s3", "jerk RMS [m/s³]"),
    ("throttle_tv_per_s", "throttle total variation [1/s]"),
    ("brake_tv_per_s", "brake total variation [1/s]"),
    ("shifts", "shifts"),
    ("energy_balance_residual", "energy balance residual [1]"),
    ("real_time_factor", "real-time factor (simulated / wall time) [1]"),
)

#: Rows of the closed-loop KPIs (:class:`~ptctrl.evaluation.kpi.MpcKpis`), shown when every
#: run has them (runs of :func:`~ptctrl.evaluation.runner.run_closed_loop`).
_CLOSED_LOOP_ROWS = (
    ("feedback", "controller reads (truth: the plant's signals; sensors)"),
    ("pedal_overlap_fraction", "throttle·brake overlap (share of samples) [1]"),
    ("infeasible_time_s", "infeasible time (full throttle, behind the trace) [s]"),
    ("locked_speed_margin_rpm", "least locked engine speed above the gear's floor [rpm]"),
    ("fallbacks", "samples on a fallback"),
)

#: Rows of the estimator's errors (:class:`~ptctrl.evaluation.estimation.EstimationErrors`)
#: of the runs on sensors.
_ESTIMATION_ROWS = (
    ("grade_rms_error_percent", "road grade RMS error [% grade]"),
    ("grade_max_error_percent", "road grade max error [% grade]"),
    ("mass_max_error_percent", "mass max error [%]"),
    ("mass_final_error_percent", "mass error at the end [%]"),
    ("speed_rms_error_kmh", "vehicle speed estimate RMS error [km/h]"),
)

#: A single-sample spike: the input steps by more than this (fraction of full pedal) and
#: steps back at the next sample [1].
SPIKE_STEP = 0.02

#: Spikes closer than this to each other form one chatter interval [s].
CHATTER_GAP_S = 2.0

#: Step-time percentiles shown in the table and written to kpis.json.
_PERCENTILES = (50, 95, 99)


def input_spikes(t: np.ndarray, u: np.ndarray, step: float = SPIKE_STEP) -> np.ndarray:
    """Times of single-sample spikes of the sampled input ``u(t)``.

    A spike at sample ``k``: ``u`` moves by more than ``step`` from ``k-1`` to ``k`` and by
    more than ``step`` back from ``k`` to ``k+1``, landing within half the smaller move of
    where it started (an excursion that the next sample undoes, not a trend).
    """
    t, u = np.asarray(t, float), np.asarray(u, float)
    if u.size < 3:
        return np.zeros(0)
    a, b = np.diff(u)[:-1], np.diff(u)[1:]
    small = np.minimum(np.abs(a), np.abs(b))
    hit = (a * b < 0) & (small > step) & (np.abs(a + b) < 0.5 * small)
    return t[1:-1][hit]


def spike_clusters(
    times: Sequence[float] | np.ndarray, gap: float = CHATTER_GAP_S
) -> list[tuple[float, float, int]]:
    """Group spike ``times`` closer than ``gap`` [s]: ``(first, last, count)`` per group."""
    groups: list[list[float]] = []
    for x in sorted(float(v) for v in times):
        if groups and x - groups[-1][-1] <= gap:
            groups[-1].append(x)
        else:
            groups.append([x])
    return [(g[0], g[-1], len(g)) for g in groups]


def step_time_percentiles_ms(run: ClosedLoopRunLike) -> dict[str, float]:
    """``{"step_ms_p50", "step_ms_p95", "step_ms_p99", "step_ms_max"}`` of the controller's
    step calls [ms]."""
    ms = np.asarray(run.run.step_time_s, float) * 1e3
    out = {f"step_ms_p{q}": float(np.percentile(ms, q)) for q in _PERCENTILES}
    out["step_ms_max"] = float(np.max(ms))
    return out


def _spikes(run: ClosedLoopRunLike) -> np.ndarray:
    res = run.run.result
    return input_spikes(res.t, res["engine.throttle"])


def _comparison_figure(runs: Mapping[str, ClosedLoopRunLike]) -> Figure:
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(9, 9.4))
    first = next(iter(runs.values()))
    ax[0].plot(first.cycle.time, first.cycle.speed_kmh, "k--", lw=1, label="cycle")
    for k, (name, run) in enumerate(runs.items()):
        res = run.run.result
        color = f"C{k}"
        ax[0].plot(res.t, m_s_to_kmh(res["vehicle.v"]), color=color, lw=1.1, label=name)
        ax[1].step(res.t, res.mode("gearbox.gear"), color=color, where="post")
        ax[2].plot(res.t, res["engine.throttle"], color=color, lw=1.0)
        spikes = _spikes(run)
        if spikes.size:
            ax[2].plot(
                spikes,
                np.interp(spikes, res.t, res["engine.throttle"]),
                "v",
                color=color,
                ms=5,
                mfc="none",
                label=f"{name}: single-sample spike",
            )
        ax[3].plot(res.t, rad_s_to_rpm(res["engine.w"]), color=color, lw=1.0)
    labels = ("vehicle speed [km/h]", "gear [-]", "throttle [1]", "engine speed [rpm]")
    for a, label in zip(ax, labels, strict=True):
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("time [s]")
    # the legends sit above the axes they explain, never on a trace
    ax[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=len(runs) + 1, fontsize=8)
    if ax[2].get_legend_handles_labels()[0]:
        ax[2].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize=8)
    fig.tight_layout()
    return fig


def _solve_time_figure(runs: Mapping[str, ClosedLoopRunLike]) -> Figure:
    """Histogram on a logarithmic time axis: the baseline's microseconds and the MPC's
    milliseconds are decades apart, and one slow sample must not squash the bars."""
    fig, ax = plt.subplots(figsize=(7, 3.4))
    all_ms = np.concatenate([np.asarray(r.run.step_time_s, float) * 1e3 for r in runs.values()])
    positive = all_ms[all_ms > 0]
    lo, hi = (positive.min(), positive.max()) if positive.size else (1e-3, 1.0)
    bins = [float(b) for b in np.geomspace(lo / 1.1, hi * 1.1, 60)]
    for name, run in runs.items():
        ms = np.clip(np.asarray(run.run.step_time_s, float) * 1e3, bins[0], None)
        ax.hist(ms, bins=bins, alpha=0.6, label=f"{name} (p95 {np.percentile(ms, 95):.3g} ms)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("controller step time [ms]")
    ax.set_ylabel("samples [count]")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=len(runs))
    fig.tight_layout()
    return fig


def _histogram_caption(runs: Mapping[str, ClosedLoopRunLike]) -> str:
    parts = []
    for name, run in runs.items():
        s = np.asarray(run.run.step_time_s, float)
        p = step_time_percentiles_ms(run)
        slow = int(np.sum(s * 1e3 > 10.0 * p["step_ms_p95"]))
        k = int(np.argmax(s))
        parts.append(
            f"{name}: {slow} of {s.size} samples above 10 × its p95, the slowest "
            f"{p['step_ms_max']:.3g} ms (sample {k} at t = {run.run.result.t[k]:.1f} s)"
        )
    return (
        "Histogram of controller step times on logarithmic axes (both counts and times), so "
        "that every controller's bars show and a slow sample does not stretch the range. "
        + "; ".join(parts)
        + ". A first sample can include compilation and solver set-up."
    )


def _chatter_text(runs: Mapping[str, ClosedLoopRunLike]) -> list[str]:
    """One paragraph per controller: throttle total variation and where it spikes."""
    out = []
    tv = {n: r.kpis.throttle_tv_per_s for n, r in runs.items()}
    calm = min(tv.values())
    for name, run in runs.items():
        spikes = _spikes(run)
        text = (
            f"{name}: throttle total variation {tv[name]:.3f} /s"
            + (f" ({tv[name] / calm:.2f} × the lowest)" if calm > 0 and len(runs) > 1 else "")
            + f", brake {run.kpis.brake_tv_per_s:.3f} /s. "
        )
        if not spikes.size:
            text += "No single-sample throttle spike."
        else:
            clusters = spike_clusters(spikes)
            chatter = [c for c in clusters if c[2] >= 3]
            single = [c for c in clusters if c[2] < 3]
            text += f"{spikes.size} single-sample throttle spike(s)"
            if chatter:
                text += "; it chatters at " + ", ".join(
                    f"{a:.1f}–{b:.1f} s ({n} spikes)" for a, b, n in chatter
                )
            if single:
                times = [x for x in spikes if any(a <= x <= b for a, b, _ in single)]
                text += "; isolated spikes at " if chatter else " at "
                text += ", ".join(f"{x:.1f}" for x in times) + " s"
            text += " (marked ▽ on the throttle trace)."
        out.append(text)
    return out


def drivability_rows(reports: Mapping[str, DrivabilityReport]) -> list[list[object]]:
    """Rows of the drivability table: one per violation kind (and the total), one column
    per controller of ``reports`` (in its order)."""
    names = list(reports)
    rows: list[list[object]] = [
        [kind, *[int(reports[n].counts.get(kind, 0)) for n in names]] for kind in VIOLATION_KINDS
    ]
    rows.append(["total", *[reports[n].total for n in names]])
    return rows


#: What each kind of violation is, for the report's note.
_KIND_TEXT = {
    "lugging": "converter locked below the gear's least engine speed",
    "upshift_speed": "an upshift ending below the least engine speed",
    "downshift_speed": "a downshift ending above the largest engine speed",
    "dwell": "a shift within the dwell of the previous one",
    "reversal": "a shift undoing the previous one within the dwell (hunting)",
    "shift_rate": "more shifts in the window than allowed",
    "lockup_gear": "lock-up clutch closed in neutral or during a shift",
    "lockup_engagement": "an engagement closing the slip faster than the slip control",
}


def _constraints_text(c: DrivabilityConstraints) -> str:
    locked = ", ".join(f"{rad_s_to_rpm(w):.0f}" for w in c.w_locked_min)
    return (
        f"Constraint set: locked-converter engine speed ≥ {locked} rpm in gears 1–4; engine "
        f"speed ≥ {rad_s_to_rpm(c.w_upshift_min):.0f} rpm after an upshift and ≤ "
        f"{rad_s_to_rpm(c.w_downshift_max):.0f} rpm after a downshift; ≥ {c.min_dwell_s:g} s "
        f"between shifts; ≤ {c.max_shifts_per_window} shifts in {c.shift_rate_window_s:g} s; "
        f"lock-up only in an engaged gear, the slip closing at ≤ {c.lockup_slip_rate_max:g} "
        "rad/s². Kinds: " + "; ".join(f"{k}: {v}" for k, v in _KIND_TEXT.items()) + ". A "
        "reversal is also a dwell violation and counts in both."
    )


def _violation_times_text(reports: Mapping[str, DrivabilityReport], most: int = 8) -> list[str]:
    out = []
    for name, rep in reports.items():
        if rep.ok:
            out.append(f"{name}: no violation.")
            continue
        parts = []
        for kind in VIOLATION_KINDS:
            times = rep.times.get(kind, ())
            if times:
                shown = ", ".join(f"{t:.1f}" for t in times[:most])
                more = f" and {len(times) - most} more" if len(times) > most else ""
                parts.append(f"{kind} at {shown}{more} s")
        out.append(f"{name}: " + "; ".join(parts) + ".")
    return out


def _sensed(runs: Mapping[str, ClosedLoopRunLike]) -> dict[str, SensedRunLike]:
    """The runs whose controller read sensors (and logged its estimates)."""
    return {
        n: r  # type: ignore[misc]
        for n, r in runs.items()
        if getattr(r.run, "feedback", "truth") == "sensors"
    }


def add_estimation_section(
    page: HtmlPage, runs: Mapping[str, SensedRunLike], errors: Mapping[str, Any]
) -> None:
    """The estimator's errors per run on sensors (a table of ``errors``, each run's
    :class:`~ptctrl.evaluation.estimation.EstimationErrors`) and its estimates against the
    plant's truth with their ±2σ bands (a figure per run)."""
    page.heading("Estimation on sensors")
    settle = {e.settle_s for e in errors.values()}
    page.paragraph(
        "These controllers read the sensor set ([sensors]: crank-tooth engine speed, "
        "turbine, output-shaft and wheel speed sensors, pedal positions, each with its rate, "
        "resolution, noise and delay) behind the road-grade and mass EKF, and were given "
        "its grade estimate. The errors compare the estimates with the plant's road grade "
        "and its vehicle mass (over the controller model's: "
        + ", ".join(f"{n} {r.mass_factor:.3g}" for n, r in runs.items())
        + "), counted from "
        + " / ".join(f"{x:g}" for x in sorted(settle))
        + " s on."
    )
    rows = [[label, *[getattr(errors[n], key) for n in runs]] for key, label in _ESTIMATION_ROWS]
    page.table(["", *runs], rows, quantities="rows")
    for name, run in runs.items():
        fig = run.plot_estimates()
        page.figure(fig, f"{name}: road grade, mass factor and speed, estimate against truth, ±2σ")
        plt.close(fig)


def add_robustness_section(page: HtmlPage, result: RobustnessView) -> None:
    """The robustness study on ``page``: its findings, the run table, the violations by
    kind per controller and its figures."""
    page.heading("Robustness suite (control-robustness study)")
    for line in result.findings():
        page.paragraph(line)
    page.paragraph(
        "Fuel vs production [%] = 100·(fuel / fuel of production on the same case − 1); "
        "fuel vs thesis [%] likewise against the thesis baseline. Distance error: driven "
        "over the trace's distance − 1. Overlap: share of the samples with throttle and "
        "brake both applied. CPU/step: process time of the controller's step call.",
        note=True,
    )
    header, rows = result.violation_table()
    page.table(header, rows)
    header, rows = result.table()
    page.table(header, rows)
    for fig, caption in result.figures():
        page.figure(fig, caption)
        plt.close(fig)


#: The data files a robustness study writes beside its page, and what they hold.
_ROBUSTNESS_FILES = (
    ("robustness.csv", "every run, every column"),
    ("robustness.md", "the tables and findings as Markdown"),
    ("robustness.json", "the rows and cases ('ptctrl report closed-loop --robustness DIR')"),
    ("summary.json", "the acceptance points and the rows"),
)


def write_robustness_report(result: RobustnessView, out_dir: Path) -> Path:
    """Write ``out_dir/index.html``: the robustness section alone (the study's page)."""
    title = "Control robustness" + (" (quick suite)" if result.quick else "")
    page = HtmlPage(title)
    page.paragraph(
        "Every controller on the standard cycles and on cases off them (an impossible "
        "trace, grades, vehicle masses, mid-cycle starts), on the mean-value plant."
    )
    for name, text in _ROBUSTNESS_FILES:
        if (Path(out_dir) / name).is_file():
            page.link(name, f"{name}: {text}")
    add_robustness_section(page, result)
    return page.write(Path(out_dir) / "index.html")


def write_closed_loop_report(
    runs: Mapping[str, ClosedLoopRunLike],
    out_dir: Path,
    *,
    index: str | None = None,
    constraints: DrivabilityConstraints | None = None,
    robustness: RobustnessView | None = None,
) -> Path:
    """Write ``out_dir/index.html`` and ``out_dir/kpis.json`` comparing controller runs.

    Parameters
    ----------
    runs
        Controller name -> run of the same cycle.
    out_dir
        Output folder (created).
    index
        Link back to a parent page (relative to ``out_dir``), e.g. the demo's index.
    constraints
        Drivability constraint set the runs are checked against (default: the shipped
        one, :meth:`DrivabilityConstraints.default`).
    robustness
        A robustness study's result to add (tables and figures), e.g.
        :meth:`ptctrl.study.control_robustness.RobustnessResult.load`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(runs)
    cycle = next(iter(runs.values())).cycle
    timing = {n: step_time_percentiles_ms(runs[n]) for n in names}
    spikes = {n: _spikes(runs[n]) for n in names}
    constraints = constraints or DrivabilityConstraints.default()
    drivability = {n: check_drivability(runs[n].run, constraints) for n in names}
    sensed = _sensed(runs)
    errors = {n: r.estimation_errors() for n, r in sensed.items()}
    estimation = {n: {"estimation": e.to_dict()} for n, e in errors.items()}
    (out_dir / "kpis.json").write_text(
        json.dumps(
            {
                n: runs[n].kpis.to_dict()
                | timing[n]
                | {
                    "throttle_spikes": int(spikes[n].size),
                    "throttle_spike_times_s": [float(x) for x in spikes[n]],
                    "drivability": drivability[n].to_dict(),
                }
                | estimation.get(n, {})
                for n in names
            },
            indent=2,
        )
    )

    page = HtmlPage(f"Closed loop on {cycle.name}")
    if index is not None:
        page.back_link(index)
    page.paragraph(
        f"{len(names)} controller(s) drive the nonlinear powertrain over {cycle.name} "
        f"({cycle.duration:.0f} s, {cycle.distance / 1e3:.2f} km). The controllers are sampled "
        "with a zero-order hold; every figure below is drawn from the recorded runs. "
        "Real-time factor: simulated time divided by the wall time of the run (above 1: "
        "faster than real time)."
    )
    page.link("kpis.json", "kpis.json: every key figure below, per controller")
    page.heading("Key figures")
    rows: list[list[object]] = []
    for key, label in _KPI_ROWS:
        rows.append([label, *[getattr(runs[n].kpis, key) for n in names]])
    closed_loop = all(isinstance(runs[n].kpis, MpcKpis) for n in names)
    if closed_loop:
        for key, label in _CLOSED_LOOP_ROWS:
            rows.append([label, *[getattr(runs[n].kpis, key) for n in names]])
    rows.append(["throttle single-sample spikes", *[int(spikes[n].size) for n in names]])
    for q in (*_PERCENTILES, "max"):
        key = f"step_ms_p{q}" if q != "max" else "step_ms_max"
        label = f"step time p{q} [ms]" if q != "max" else "step time max [ms]"
        rows.append([label, *[timing[n][key] for n in names]])
    if closed_loop:
        for q in ("p50", "p99"):
            label = f"step CPU time {q} [ms]"
            rows.append([label, *[runs[n].kpis.step_cpu_ms[q] for n in names]])
    page.table(["", *names], rows, quantities="rows")
    page.paragraph(
        "Total variation: Σ|u[k+1] − u[k]| of the held command over the cycle, per second; "
        "it grows when an input chatters. A single-sample spike: the throttle moves by more "
        f"than {100 * SPIKE_STEP:g} % of full pedal and the next sample undoes it. Step "
        "time: wall time of the controller's step call; step CPU time: the process time "
        "over it, which a loaded machine does not inflate.",
        note=True,
    )
    page.heading("Drivability")
    page.paragraph(
        "Violations of the drivability constraint set by kind (check_drivability on the "
        "recorded run; 0 everywhere: the controller kept every constraint)."
    )
    page.table(["violations", *names], drivability_rows(drivability), quantities="rows")
    for text in _violation_times_text(drivability):
        page.paragraph(text)
    page.paragraph(_constraints_text(constraints), note=True)
    page.heading("Trajectories")
    fig = _comparison_figure(runs)
    page.figure(fig, "vehicle speed against the cycle, gear, throttle and engine speed")
    plt.close(fig)
    page.heading("Input chatter")
    for text in _chatter_text(runs):
        page.paragraph(text)
    page.heading("Controller step time")
    fig = _solve_time_figure(runs)
    page.figure(fig, _histogram_caption(runs))
    plt.close(fig)
    if sensed:
        add_estimation_section(page, sensed, errors)
    if robustness is not None:
        add_robustness_section(page, robustness)
    return page.write(out_dir / "index.html")
