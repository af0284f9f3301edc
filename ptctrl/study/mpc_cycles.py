"""Study ``mpc-cycles``: baseline vs throttle MPC vs shift MPC vs the DP optimum on cycles.

Every controller drives the same mean-value plant from the same standstill on UDDS, HWFET
and WLTC (``--quick``: their first 120 s) at a 0.1 s sample period. The table has fuel (g,
L/100 km), speed RMS and max error, jerk RMS, shifts, time in each gear, the per-step
solve time p50/p95/p99/max, fallbacks and the real-time factor; the DP rows add the
quasi-static fuel of the optimum and its error against the closed-loop replay. A second
table compares the shift MPC's two methods for the integer decision (quasi-static
enumeration vs one RTI solve per gear sequence) on a UDDS segment. The acceptance of
issue 8 (shift MPC ≥ 3 % less fuel than the baseline on UDDS and WLTC, speed RMS error
≤ 1 km/h, lower jerk RMS, no more shifts, within 3 % of the DP optimum) is evaluated from
the measured numbers, never assumed.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping
from typing import Any

import numpy as np

from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.study.base import Study, StudyContext, StudyOutput

__all__ = ["CONTROLLERS", "CYCLES", "STUDY", "acceptance", "plan_figure", "run_row"]

#: Cycles of the study.
CYCLES = ("udds", "hwfet", "wltc")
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


def _ensure_registered() -> None:
    from ptctrl.mpc import dp, shift_mpc
    from ptctrl.mpc.registry import CONTROLLERS as known
    from ptctrl.mpc.registry import register_controller

    if "shift-mpc" not in known:
        register_controller("shift-mpc", shift_mpc.from_context)
    if "dp" not in known:
        register_controller("dp", dp.from_context)
    if "dp-mpc" not in known:
        register_controller("dp-mpc", shift_mpc.dp_replay_from_context)


def run_row(
    controller: str,
    cycle: DriveCycle,
    params: Mapping[str, float],
    options: Mapping[str, Any] | None = None,
) -> tuple[dict[str, Any], Any]:
    """Run one controller on one cycle: ``(table row, ClosedLoopRun)``."""
    from ptctrl.mpc.runner import run_closed_loop

    run = run_closed_loop(controller, cycle, params=params, dt=0.1, options=dict(options or {}))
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


def acceptance(rows: list[dict[str, Any]], cycle: str) -> dict[str, Any]:
    """Issue 8's shift-MPC acceptance on ``cycle`` from the table rows."""
    by = {r["controller"]: r for r in rows if r["cycle"] == cycle}
    base, mpc = by.get("baseline"), by.get("shift-mpc")
    if base is None or mpc is None:
        return {}
    saving = 100 * (1 - mpc["fuel_l_per_100km"] / base["fuel_l_per_100km"])
    out: dict[str, Any] = {
        "fuel_saving_pct": saving,
        "fuel_saving_ge_3pct": saving >= 3.0,
        "speed_rms_le_1kmh": mpc["speed_rms_error_kmh"] <= 1.0,
        "lower_jerk": mpc["jerk_rms_m_s3"] < base["jerk_rms_m_s3"],
        "no_more_shifts": mpc["shifts"] <= base["shifts"],
    }
    for name in ("dp", "dp-mpc"):
        if name in by:
            gap = 100 * (mpc["fuel_l_per_100km"] / by[name]["fuel_l_per_100km"] - 1)
            out[f"above_{name}_pct"] = gap
            out[f"within_3pct_of_{name}"] = gap <= 3.0
    return out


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

    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    names = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    width = 0.8 / max(len(names), 1)
    for i, name in enumerate(names):
        for j, key in enumerate(("fuel_l_per_100km", "jerk_rms_m_s3", "shifts")):
            vals = [
                next((r[key] for r in rows if r["cycle"] == c and r["controller"] == name), np.nan)
                for c in cycles
            ]
            ax[j].bar(np.arange(len(cycles)) + i * width, vals, width, label=name)
    for a, title in zip(ax, ("fuel [L/100 km]", "jerk RMS [m/s³]", "shifts"), strict=True):
        a.set_xticks(np.arange(len(cycles)) + 0.4 - width / 2, cycles)
        a.set_title(title)
        a.grid(True, axis="y", alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.tight_layout()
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
    ax[2].plot(plan.time, plan.engine_speed * 30 / np.pi)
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
    from ptctrl.mpc.registry import CONTROLLERS as known
    from ptctrl.powertrain import default_parameters

    _ensure_registered()
    params = default_parameters(overrides=dict(ctx.params))
    duration = 120.0 if ctx.quick else None
    cycles = [load_cycle(n) if duration is None else load_cycle(n).segment(0.0, duration)
              for n in CYCLES]  # fmt: skip
    names = [c for c in CONTROLLERS if c in known]
    rows: list[dict[str, Any]] = []
    files = []
    for cycle in cycles:
        for name in names:
            row, run = run_row(name, cycle, params, OPTIONS.get(name))
            rows.append(row)
            ctx.progress(
                f"{cycle.name} {name}: {row['fuel_g']:.1f} g, {row['fuel_l_per_100km']:.2f} "
                f"L/100 km, RMS {row['speed_rms_error_kmh']:.2f} km/h, jerk "
                f"{row['jerk_rms_m_s3']:.2f}, {row['shifts']} shifts, solve p50 "
                f"{row['solve_p50_ms']:.2f} ms"
            )
            if name in ("shift-mpc", "dp"):
                tag = cycle.name.split("[")[0]
                files.append(ctx.save_figure(run.plot(), f"{tag}_{name}.png"))
                if name == "dp":
                    fig = plan_figure(run.controller.plan, cycle)
                    files.append(ctx.save_figure(fig, f"{tag}_dp_plan.png"))
    tags = [c.name for c in cycles]
    methods = []
    segment = load_cycle("udds").segment(0.0, 60.0 if ctx.quick else 200.0)
    for label, opts in METHODS.items():
        row, _ = run_row("shift-mpc", segment, params, opts)
        row["method"] = label
        methods.append(row)
        ctx.progress(f"method {label}: solve p50 {row['solve_p50_ms']:.2f} ms, "
                     f"p99 {row['solve_p99_ms']:.2f} ms, {row['fuel_g']:.1f} g")  # fmt: skip
    acc = {t.split("[")[0]: acceptance(rows, t) for t in tags if t.startswith(("udds", "wltc"))}
    method_cols = ("method", *(c for c in _COLUMNS if c not in ("cycle", "controller")))
    md = (
        "# mpc-cycles\n\n"
        + _markdown(rows, _COLUMNS)
        + "\n## Shift MPC: method of the integer decision\n\n"
        + _markdown(methods, method_cols)
    )
    files.append(ctx.path("table.md"))
    ctx.path("table.md").write_text(md)
    _write_csv(ctx.path("table.csv"), rows, _COLUMNS)
    files.append(ctx.path("table.csv"))
    files.append(ctx.save_figure(_bar_figure(rows, tags), "comparison.png"))
    summary = {"rows": rows, "methods": methods, "acceptance": acc, "quick": ctx.quick}
    files.append(ctx.save_json(summary, "summary.json"))
    for cyc, a in acc.items():
        if a:
            ctx.progress(
                f"acceptance {cyc}: saving {a['fuel_saving_pct']:.1f} % "
                f"({'met' if all(v for k, v in a.items() if isinstance(v, bool)) else 'not met'})"
            )
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="mpc-cycles",
    title="Baseline vs throttle MPC vs shift MPC vs DP optimum on UDDS, HWFET, WLTC",
    reproduces="issue 8 item 10 and the shift-MPC acceptance (fuel, tracking, jerk, shifts)",
    run=_run,
)
