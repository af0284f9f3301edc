"""Study ``launch-mvem``: wide-open-throttle launch from rest on a flat road."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ptctrl.controllers import PedalProfile
from ptctrl.powertrain.scenarios import run_profile
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

__all__ = ["STUDY", "launch_summary"]


def launch_summary(res) -> dict[str, float]:
    """Key figures of a launch: 0–100 km/h time, top speed, shifts, fuel."""
    t, v = res.t, m_s_to_kmh(res["vehicle.v"])
    reached = np.where(v >= 100.0)[0]
    fuel = float(
        np.sum(0.5 * (res["engine.fuel_rate"][1:] + res["engine.fuel_rate"][:-1]) * np.diff(t))
    )
    return {
        "time_0_100_kmh_s": float(t[reached[0]]) if reached.size else float("nan"),
        "speed_end_kmh": float(v[-1]),
        "max_engine_rpm": float(rad_s_to_rpm(np.max(res["engine.w"]))),
        "shifts": sum(1 for e in res.events if e.path == "gearbox.gear"),
        "fuel_g": fuel * 1e3,
        "energy_balance_residual": res.energy_balance().residual,
    }


def _run(ctx: StudyContext) -> StudyOutput:
    t_final = 12.0 if ctx.quick else 25.0
    run = run_profile(PedalProfile(throttle=lambda t: 1.0), t_final, params=ctx.params)
    res = run.result
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    ax[0].plot(res.t, m_s_to_kmh(res["vehicle.v"]))
    ax[0].set_ylabel("speed [km/h]")
    ax[1].plot(res.t, res["vehicle.a"])
    ax[1].set_ylabel("acceleration [m/s²]")
    ax[2].plot(res.t, rad_s_to_rpm(res["engine.w"]), label="engine / pump")
    ax[2].plot(res.t, rad_s_to_rpm(res["converter.w_t"]), label="turbine")
    ax[2].set_ylabel("speed [rpm]")
    ax[2].legend()
    ax[3].step(res.t, res.mode("gearbox.gear"), where="post")
    ax[3].set_ylabel("gear")
    ax[3].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle("WOT launch from rest, mean-value engine")
    files = [ctx.save_figure(fig, "launch.png")]
    res.to_dataframe().to_csv(ctx.path("launch.csv"))
    files.append(ctx.path("launch.csv"))
    summary = launch_summary(res)
    files.append(ctx.save_json(summary, "summary.json"))
    ctx.progress(f"launch: 0-100 km/h in {summary['time_0_100_kmh_s']:.1f} s")
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="launch-mvem",
    title="Wide-open-throttle launch from rest with the mean-value engine",
    reproduces="thesis Chapter 5 launch (Figs. 5.5-5.7, mean-value variant)",
    run=_run,
)
