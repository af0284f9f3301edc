"""Closed-loop report: KPI table, trajectories and solve-time histogram of cycle runs."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ptctrl.powertrain.runs import CycleRun
from ptctrl.reports.html import HtmlPage
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

__all__ = ["write_closed_loop_report"]

_KPI_ROWS = (
    ("fuel_l_per_100km", "fuel [L/100 km]"),
    ("fuel_g", "fuel [g]"),
    ("speed_rms_error_kmh", "speed RMS error [km/h]"),
    ("speed_max_error_kmh", "speed max error [km/h]"),
    ("within_2kmh_fraction", "time within ±2 km/h [1]"),
    ("jerk_rms_m_s3", "jerk RMS [m/s³]"),
    ("shifts", "shifts"),
    ("energy_balance_residual", "energy balance residual [1]"),
    ("real_time_factor", "real-time factor [x]"),
)


def _comparison_figure(runs: Mapping[str, CycleRun]):  # type: ignore[no-untyped-def]
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(9, 9))
    first = next(iter(runs.values()))
    ax[0].plot(first.cycle.time, first.cycle.speed_kmh, "k--", lw=1, label="cycle")
    for name, run in runs.items():
        res = run.run.result
        ax[0].plot(res.t, m_s_to_kmh(res["vehicle.v"]), lw=1.1, label=name)
        ax[1].step(res.t, res.mode("gearbox.gear"), where="post", label=name)
        ax[2].plot(res.t, res["engine.throttle"], lw=1.0, label=name)
        ax[3].plot(res.t, rad_s_to_rpm(res["engine.w"]), lw=1.0, label=name)
    for a, label in zip(ax, ("speed [km/h]", "gear", "throttle [1]", "engine [rpm]"), strict=True):
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
    ax[0].legend(loc="upper right", fontsize=8)
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def _solve_time_figure(runs: Mapping[str, CycleRun]):  # type: ignore[no-untyped-def]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for name, run in runs.items():
        ms = run.run.step_time_s * 1e3
        ax.hist(ms, bins=40, alpha=0.6, label=f"{name} (p99 {np.percentile(ms, 99):.2f} ms)")
    ax.set_xlabel("controller step time [ms]")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_closed_loop_report(runs: Mapping[str, CycleRun], out_dir: Path) -> Path:
    """Write ``out_dir/index.html`` and ``out_dir/kpis.json`` comparing controller runs.

    Parameters
    ----------
    runs
        Controller name -> run of the same cycle.
    out_dir
        Output folder (created).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(runs)
    cycle = next(iter(runs.values())).cycle
    page = HtmlPage(f"Closed loop on {cycle.name}")
    page.paragraph(
        f"{len(names)} controller(s) drive the nonlinear powertrain over {cycle.name} "
        f"({cycle.duration:.0f} s, {cycle.distance / 1e3:.2f} km). The controllers are sampled "
        "with a zero-order hold; every figure below is drawn from the recorded runs."
    )
    page.heading("Key figures")
    rows = []
    for key, label in _KPI_ROWS:
        rows.append([label, *[getattr(runs[n].kpis, key) for n in names]])
    for q in (50, 95, 99):
        rows.append(
            [
                f"step time p{q} [ms]",
                *[float(np.percentile(runs[n].run.step_time_s, q) * 1e3) for n in names],
            ]
        )
    page.table(["", *names], rows)
    page.heading("Trajectories")
    fig = _comparison_figure(runs)
    page.figure(fig, "speed, gear, throttle and engine speed")
    plt.close(fig)
    page.heading("Controller step time")
    fig = _solve_time_figure(runs)
    page.figure(fig, "histogram of controller step times")
    plt.close(fig)
    (out_dir / "kpis.json").write_text(
        json.dumps(
            {
                n: runs[n].kpis.to_dict()
                | {
                    "step_ms_p50": float(np.percentile(runs[n].run.step_time_s, 50) * 1e3),
                    "step_ms_p99": float(np.percentile(runs[n].run.step_time_s, 99) * 1e3),
                }
                for n in names
            },
            indent=2,
        )
    )
    return page.write(out_dir / "index.html")
