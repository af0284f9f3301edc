"""Study ``mpc-cycles``: baseline vs throttle MPC vs shift MPC vs the DP optimum on cycles.

Every controller drives the same mean-value plant from the same standstill on UDDS, HWFET
and WLTC at a 0.1 s sample period (``--quick``: the first :data:`QUICK_SECONDS` of each,
a smoke test of the pipeline whose numbers are not the acceptance). The table has fuel
(g, L/100 km), speed RMS and max error, jerk RMS, shifts, time in each gear, the per-step
solve time p50/p95/p99/max, fallbacks and the real-time factor; the DP rows add the
quasi-static fuel of the optimum and its error against the closed-loop replay. Two DP
references are reported: ``dp`` replays the optimal gears and lock-up with the baseline
driver's pedals, ``dp-mpc`` with the shift MPC's own throttle MPC — the like-for-like
reference for the shift MPC's gear planner (same pedals, same lock-up command, only the
gear and lock-up decisions differ). A second table compares the shift MPC's two methods
for the integer decision (quasi-static enumeration vs one RTI solve per gear sequence) on
a UDDS segment. The acceptance of issue 8 (shift MPC ≥ 3 % less fuel than the baseline on
UDDS and WLTC, speed RMS error ≤ 1 km/h, lower jerk RMS, no more shifts, within 3 % of the
DP optimum, step time p99 below the sample period and p50 ≤ 10 ms) is evaluated from the
measured numbers, never assumed, against both DP references, and printed. The full mode
also runs the throttle and shift MPC on the multi-cycle plant (crank-angle engine) over
the first :data:`MULTICYCLE_SECONDS` of UDDS — their models stay mean-value — and lists
crashes and fallbacks (issue 8: none).
"""

from __future__ import annotations

import csv
from collections.abc import Mapping
from typing import Any

import numpy as np

from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.errors import PtctrlError
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import rad_s_to_rpm

__all__ = [
    "CONTROLLERS",
    "CYCLES",
    "QUICK_SECONDS",
    "STUDY",
    "acceptance",
    "acceptance_table",
    "plan_figure",
    "run_row",
]

#: Cycles of the study.
CYCLES = ("udds", "hwfet", "wltc")
#: Cycles on which issue 8's acceptance is required (HWFET is reported for information).
ACCEPTANCE_CYCLES = ("udds", "wltc")
#: Length of the segment of each cycle in quick mode [s] (a launch on each).
QUICK_SECONDS = 30.0
#: Sample period of every controller [s].
DT = 0.1
#: Controllers (registry names) in table order; throttle-mpc is skipped if not registered.
#: ``dp`` replays the DP optimum with the baseline driver's pedals, ``dp-mpc`` with the
#: shift MPC's throttle MPC (the same pedals as the shift MPC: a like-for-like reference
#: for its gear planner).
CONTROLLERS = ("baseline", "throttle-mpc", "shift-mpc", "dp", "dp-mpc")
#: Controller options used by the study (registry factories' ``options``).
OPTIONS: dict[str, dict[str, Any]] = {"shift-mpc": {}, "dp": {}}
#: Shift-MPC variants compared on a segment (method of the integer decision, throttle).
METHODS: dict[str, dict[str, Any]] = {
    "quasi-static + throttle MPC": {},
    "quasi-static + driver": {"throttle": "driver"},
    "nlp enumeration (RTI per sequence)": {"gear_method": "nlp"},
}
_COLUMNS = (
    "cycle",
    "controller",
    "distance_km",
    "fuel_g",
    "fuel_l_per_100km",
    "speed_rms_error_kmh",
    "speed_max_error_kmh",
    "jerk_rms_m_s3",
    "shifts",
    "time_in_gear_s",
    "solve_p50_ms",
    "solve_p95_ms",
    "solve_p99_ms",
    "solve_max_ms",
    "fallbacks",
    "real_time_factor",
    "dp_quasi_static_fuel_g",
    "dp_quasi_static_error_pct",
)


def run_row(
    controller: str,
    cycle: DriveCycle,
    params: Mapping[str, float],
    options: Mapping[str, Any] | None = None,
    plant: str = "mvem",
) -> tuple[dict[str, Any], Any]:
    """Run one controller on one cycle (on ``plant``): ``(table row, ClosedLoopRun)``."""
    from ptctrl.evaluation.runner import run_closed_loop

    run = run_closed_loop(
        controller, cycle, plant=plant, params=params, dt=DT, options=dict(options or {})
    )
    k = run.kpis
    row: dict[str, Any] = {
        "cycle": cycle.name,
        "controller": controller,
        "distance_km": k.distance_km,
        "fuel_g": k.fuel_g,
        "fuel_l_per_100km": k.fuel_l_per_100km,
        "speed_rms_error_kmh": k.speed_rms_error_kmh,
        "speed_max_error_kmh": k.speed_max_error_kmh,
        "jerk_rms_m_s3": k.jerk_rms_m_s3,
        "shifts": k.shifts,
        "time_in_gear_s": {g: round(s, 1) for g, s in k.time_in_gear_s.items()},
        **{f"solve_{q}_ms": k.solve_ms[q] for q in ("p50", "p95", "p99", "max")},
        "fallbacks": k.fallbacks,
        "real_time_factor": k.real_time_factor,
    }
    plan = getattr(run.controller, "plan", None) or getattr(run.controller, "replay", None)
    if controller in ("dp", "dp-mpc") and plan is not None:
        row["dp_quasi_static_fuel_g"] = plan.fuel_total_g
        row["dp_quasi_static_error_pct"] = 100 * (plan.fuel_total_g / k.fuel_g - 1)
        row["dp_shifts_planned"] = plan.shifts
        row["dp_solve_s"] = plan.solve_time_s
    return row, run


#: Length of the UDDS segment run on the multi-cycle plant in full mode [s].
MULTICYCLE_SECONDS = 120.0


def _multicycle_rows(ctx: StudyContext) -> list[dict[str, Any]]:
    """Throttle and shift MPC on the crank-angle plant (their models stay mean-value;
    the plant's engine is the multi-cycle one): zero crashes and fallbacks expected."""
    from ptctrl.powertrain import default_parameters

    params = default_parameters("multicycle", dict(ctx.params))
    segment = load_cycle("udds").segment(0.0, MULTICYCLE_SECONDS)
    out = []
    for name in ("throttle-mpc", "shift-mpc"):
        try:
            row, _ = run_row(name, segment, params, OPTIONS.get(name), plant="multicycle")
        except PtctrlError as exc:
            out.append(_failed_row(name, segment, exc))
            ctx.progress(f"multicycle {name}: FAILED ({str(exc)[:200]})")
            continue
        row["plant"] = "multicycle"
        out.append(row)
        ctx.progress(
            f"multicycle {segment.name} {name}: {row['fuel_g']:.1f} g, RMS "
            f"{row['speed_rms_error_kmh']:.2f} km/h, {row['fallbacks']} fallbacks, RTF "
            f"{row['real_time_factor']:.2f}"
        )
    return out


def _failed_row(controller: str, cycle: DriveCycle, exc: Exception) -> dict[str, Any]:
    """A table row for a run that raised: every KPI NaN, the error kept."""
    row: dict[str, Any] = {c: float("nan") for c in _COLUMNS}
    row.update(cycle=cycle.name, controller=controller, time_in_gear_s={})
    row["error"] = f"{type(exc).__name__}: {exc}"[:500]
    return row


def acceptance(rows: list[dict[str, Any]], cycle: str) -> dict[str, Any]:
    """Issue 8's shift-MPC acceptance on ``cycle`` from the table rows.

    Fuel is compared in L/100 km (the runs' distances differ by their tracking errors);
    the gap to each DP reference is ``shift MPC / reference − 1`` [%] (negative: the
    shift MPC used less fuel than the replayed optimum).
    """
    by = {r["controller"]: r for r in rows if r["cycle"] == cycle}
    base, mpc = by.get("baseline"), by.get("shift-mpc")
    if base is None or mpc is None:
        return {}
    if "error" in base or "error" in mpc:
        return {"run_failed": False}
    saving = 100 * (1 - mpc["fuel_l_per_100km"] / base["fuel_l_per_100km"])
    out: dict[str, Any] = {
        "fuel_saving_pct": saving,
        "fuel_saving_ge_3pct": saving >= 3.0,
        "speed_rms_le_1kmh": mpc["speed_rms_error_kmh"] <= 1.0,
        "lower_jerk": mpc["jerk_rms_m_s3"] < base["jerk_rms_m_s3"],
        "no_more_shifts": mpc["shifts"] <= base["shifts"],
        "solve_p99_below_dt": mpc["solve_p99_ms"] < 1e3 * DT,
        "solve_p50_le_10ms": mpc["solve_p50_ms"] <= 10.0,
    }
    for name in ("dp", "dp-mpc"):
        if name in by:
            gap = 100 * (mpc["fuel_l_per_100km"] / by[name]["fuel_l_per_100km"] - 1)
            out[f"above_{name}_pct"] = gap
            out[f"within_3pct_of_{name}"] = bool(gap <= 3.0)  # NaN (failed run): False
    return out


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def acceptance_table(rows: list[dict[str, Any]], cycles: list[str]) -> str:
    """Markdown table of the acceptance points per cycle: the measured value against
    the threshold and whether it holds."""
    by = {(r["cycle"], r["controller"]): r for r in rows}
    lines = [
        "| cycle | point | shift MPC | reference | verdict |",
        "|---|---|---|---|---|",
    ]
    for cyc in cycles:
        a = acceptance(rows, cyc)
        if not a:
            continue
        if "run_failed" in a:
            lines.append(f"| {cyc} | closed-loop runs complete | failed | — | NOT met |")
            continue
        base, mpc = by[(cyc, "baseline")], by[(cyc, "shift-mpc")]
        points = [
            ("fuel saving ≥ 3 %", f"{a['fuel_saving_pct']:.1f} %",
             f"baseline {base['fuel_l_per_100km']:.2f} L/100 km", a["fuel_saving_ge_3pct"]),
            ("speed RMS ≤ 1 km/h", f"{mpc['speed_rms_error_kmh']:.3f} km/h", "1 km/h",
             a["speed_rms_le_1kmh"]),
            ("lower jerk RMS", f"{mpc['jerk_rms_m_s3']:.3f} m/s³",
             f"baseline {base['jerk_rms_m_s3']:.3f} m/s³", a["lower_jerk"]),
            ("no more shifts", str(mpc["shifts"]), f"baseline {base['shifts']}",
             a["no_more_shifts"]),
            ("step time p99 < dt", f"{mpc['solve_p99_ms']:.1f} ms", f"{1e3 * DT:g} ms",
             a["solve_p99_below_dt"]),
            ("step time p50 ≤ 10 ms", f"{mpc['solve_p50_ms']:.2f} ms", "10 ms",
             a["solve_p50_le_10ms"]),
        ]  # fmt: skip
        for name in ("dp-mpc", "dp"):
            if f"above_{name}_pct" in a:
                reference = by[(cyc, name)]
                points.append((
                    f"within 3 % of {name}", f"{a[f'above_{name}_pct']:+.1f} %",
                    f"{name} {reference['fuel_l_per_100km']:.2f} L/100 km",
                    a[f"within_3pct_of_{name}"],
                ))  # fmt: skip
        for point, value, ref, ok in points:
            lines.append(f"| {cyc} | {point} | {value} | {ref} | {_verdict(ok)} |")
    return "\n".join(lines) + "\n"


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"
    if isinstance(v, dict):
        return " ".join(f"{k}:{x:g}" for k, x in v.items())
    return str(v)


def _markdown(rows: list[dict[str, Any]], columns: tuple[str, ...]) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _write_csv(path: Any, rows: list[dict[str, Any]], columns: tuple[str, ...]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: _fmt(r.get(c, "")) for c in columns})


def _bar_figure(rows: list[dict[str, Any]], cycles: list[str]) -> Any:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 4.4))
    names = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    width = 0.8 / max(len(names), 1)

    def value(cycle: str, name: str, key: str) -> float:
        return next(
            (r[key] for r in rows if r["cycle"] == cycle and r["controller"] == name), np.nan
        )

    for i, name in enumerate(names):
        x = np.arange(len(cycles)) + i * width
        # fuel against the baseline of the same cycle: the differences are a few %
        saving = [
            100.0
            * (value(c, name, "fuel_l_per_100km") / value(c, "baseline", "fuel_l_per_100km") - 1.0)
            for c in cycles
        ]
        ax[0].bar(x, saving, width, label=name)
        for j, key in ((1, "jerk_rms_m_s3"), (2, "shifts")):
            ax[j].bar(x, [value(c, name, key) for c in cycles], width)
    titles = ("fuel vs baseline [%]", "jerk RMS [m/s³]", "shifts")
    for a, title in zip(ax, titles, strict=True):
        a.set_xticks(np.arange(len(cycles)) + 0.4 - width / 2, cycles)
        a.set_title(title)
        a.grid(True, axis="y", alpha=0.3)
    ax[0].axhline(0.0, color="k", lw=0.6)
    fig.legend(loc="lower center", ncol=len(names), fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def plan_figure(plan: Any, cycle: DriveCycle) -> Any:
    """The DP optimum (:class:`~ptctrl.mpc.dp.DpResult`): speed, gear and lock-up, and the
    quasi-static engine operating point along the cycle."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    ax[0].plot(cycle.time, cycle.speed_kmh, "k", lw=0.8)
    ax[0].set_ylabel("speed [km/h]")
    ax[1].step(plan.time, plan.gear, where="post", label="gear")
    ax[1].fill_between(plan.time, 0.5, 0.5 + plan.lockup, step="post", alpha=0.3,
                       label="lock-up engaged")  # fmt: skip
    ax[1].set_ylabel("gear")
    ax[1].legend(loc="upper right")
    ax[2].plot(plan.time, rad_s_to_rpm(plan.engine_speed))
    ax[2].set_ylabel("engine [rpm]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(
        f"DP optimum on {plan.cycle}: {plan.fuel_total_g:.1f} g (quasi-static), "
        f"{plan.shifts} shifts, {plan.lockup_engagements} lock-up engagements"
    )
    fig.tight_layout()
    return fig


def _run(ctx: StudyContext) -> StudyOutput:
    from ptctrl.evaluation.registry import CONTROLLERS as known
    from ptctrl.powertrain import default_parameters

    params = default_parameters(overrides=dict(ctx.params))
    full = [load_cycle(n) for n in CYCLES]
    cycles = [c.segment(0.0, QUICK_SECONDS) for c in full] if ctx.quick else full
    names = [c for c in CONTROLLERS if c in known]
    rows: list[dict[str, Any]] = []
    files = []
    for cycle in cycles:
        for name in names:
            try:
                row, run = run_row(name, cycle, params, OPTIONS.get(name))
            except PtctrlError as exc:  # recorded in the table and the summary, not fatal
                rows.append(_failed_row(name, cycle, exc))
                ctx.progress(f"{cycle.name} {name}: FAILED ({str(exc)[:200]})")
                continue
            rows.append(row)
            ctx.progress(
                f"{cycle.name} {name}: {row['fuel_g']:.1f} g, {row['fuel_l_per_100km']:.2f} "
                f"L/100 km, RMS {row['speed_rms_error_kmh']:.2f} km/h, jerk "
                f"{row['jerk_rms_m_s3']:.2f}, {row['shifts']} shifts, solve p50 "
                f"{row['solve_p50_ms']:.2f} ms"
            )
            if name in ("shift-mpc", "dp") and (not ctx.quick or cycle is cycles[0]):
                tag = cycle.name.split("[")[0]
                files.append(ctx.save_figure(run.plot(), f"{tag}_{name}.png"))
                if name == "dp":
                    fig = plan_figure(run.controller.plan, cycle)
                    files.append(ctx.save_figure(fig, f"{tag}_dp_plan.png"))
    tags = [c.name for c in cycles]
    methods = []
    segment = load_cycle("udds").segment(0.0, 25.0 if ctx.quick else 200.0)
    for label, opts in METHODS.items():
        row, _ = run_row("shift-mpc", segment, params, opts)
        row["method"] = label
        methods.append(row)
        ctx.progress(f"method {label}: solve p50 {row['solve_p50_ms']:.2f} ms, "
                     f"p99 {row['solve_p99_ms']:.2f} ms, {row['fuel_g']:.1f} g")  # fmt: skip
    required = [t for t in tags if t.startswith(ACCEPTANCE_CYCLES)]
    acc = {t.split("[")[0]: acceptance(rows, t) for t in tags}
    for t, a in acc.items():
        if a:
            a["required"] = t in ACCEPTANCE_CYCLES
    method_cols = ("method", *(c for c in _COLUMNS if c not in ("cycle", "controller")))
    acc_md = acceptance_table(rows, required + [t for t in tags if t not in required])
    note = (
        "Quick mode: short segments, a smoke test — these are not the acceptance numbers.\n\n"
        if ctx.quick
        else ""
    )
    md = (
        "# mpc-cycles\n\n"
        + note
        + _markdown(rows, _COLUMNS)
        + "\n## Acceptance (issue 8; HWFET for information)\n\n"
        + acc_md
        + "\n## Shift MPC: method of the integer decision\n\n"
        + _markdown(methods, method_cols)
    )
    files.append(ctx.path("table.md"))
    ctx.path("table.md").write_text(md)
    _write_csv(ctx.path("table.csv"), rows, _COLUMNS)
    files.append(ctx.path("table.csv"))
    files.append(ctx.save_figure(_bar_figure(rows, tags), "comparison.png"))
    multicycle = [] if ctx.quick else _multicycle_rows(ctx)
    if multicycle:
        md += (
            f"\n## On the multi-cycle (crank-angle engine) plant: UDDS 0-{MULTICYCLE_SECONDS:g} s"
            "\n\n" + _markdown(multicycle, _COLUMNS)
        )
        ctx.path("table.md").write_text(md)
    summary = {
        "rows": rows,
        "methods": methods,
        "acceptance": acc,
        "multicycle": multicycle,
        "quick": ctx.quick,
    }
    files.append(ctx.save_json(summary, "summary.json"))
    kpi_cols = (
        "cycle", "controller", "fuel_g", "fuel_l_per_100km", "speed_rms_error_kmh",
        "jerk_rms_m_s3", "shifts", "solve_p50_ms", "solve_p99_ms",
    )  # fmt: skip
    ctx.progress("\n" + note + _markdown(rows, kpi_cols) + "\n" + acc_md)
    for cyc in ACCEPTANCE_CYCLES:
        a = acc.get(cyc) or next((v for k, v in acc.items() if k.startswith(cyc)), {})
        if a:
            ok = all(v for k, v in a.items() if isinstance(v, bool) and k != "required")
            saving = a.get("fuel_saving_pct", float("nan"))
            ctx.progress(f"acceptance {cyc}: saving {saving:.1f} % ({_verdict(ok)})")
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="mpc-cycles",
    title="Baseline vs throttle MPC vs shift MPC vs DP optimum on UDDS, HWFET, WLTC",
    reproduces="issue 8 item 10 and the shift-MPC acceptance (fuel, tracking, jerk, shifts)",
    run=_run,
)
