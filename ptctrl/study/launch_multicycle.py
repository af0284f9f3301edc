"""Study ``launch-multicycle``: the crank-angle engine in the powertrain (thesis Ch. 5).

Wide-open-throttle launch from rest on a flat road with the engine idling at 600 rpm
(thesis Figs. 5.5–5.7), with the multi-cycle engine and, overlaid, the mean-value
engine on the same car: actual vs sampled engine speed (the speed each cycle latches at
its start, eq. 5.1), vehicle velocity and acceleration with the engine pulsation, pump vs
turbine torque. The same launch uphill (grade 6 %) and at part load (throttle 30 %).
The converter as a filter: the firing-order torque ripple per gear on the pump and the
turbine shaft (:mod:`ptctrl.analysis.torque_ripple`).

Outputs are recorded every millisecond (a 10 Hz controller), so the firing pulses are
resolved. Quick mode: 2.5 s launches without JIT (CI compiles nothing), full mode 20 s.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ptctrl.analysis.torque_ripple import ripple_by_gear
from ptctrl.controllers import PedalProfile
from ptctrl.powertrain import build_powertrain
from ptctrl.powertrain.scenarios import run_profile
from ptctrl.sim import SolverOptions
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import m_s_to_kmh, rpm_to_rad_s

__all__ = ["GRADE_UPHILL", "IDLE_RPM", "STUDY", "agreement", "sampled_speed"]

RPM = rpm_to_rad_s(1.0)
#: Idle speed of the launch (thesis: engine from 600 rpm).
IDLE_RPM = 600.0
#: Uphill grade of the third run (6 %) [rad].
GRADE_UPHILL = math.atan(0.06)
PART_LOAD = 0.3
RECORD_DT = 1e-3


def sampled_speed(res: Any) -> np.ndarray:
    """The engine speed the combustion model last latched [rad/s]: at every sample, the
    ``w_cycle`` of the cylinder whose cycle started most recently."""
    starts = np.column_stack([res[f"engine.cyl{i}_theta0"] for i in (1, 2, 3, 4)])
    speeds = np.column_stack([res[f"engine.cyl{i}_w_cycle"] for i in (1, 2, 3, 4)])
    return speeds[np.arange(len(starts)), np.argmax(starts, axis=1)]


def agreement(mvem: Any, multicycle: Any, after_s: float = 2.0) -> dict[str, float]:
    """Vehicle speed and fuel of the two engines: largest relative speed deviation at
    every whole second after ``after_s`` and the relative fuel difference."""
    seconds = np.arange(math.ceil(after_s), math.floor(min(mvem.t[-1], multicycle.t[-1])) + 1)
    v_mv = np.interp(seconds, mvem.t, mvem["vehicle.v"])
    v_mc = np.interp(seconds, multicycle.t, multicycle["vehicle.v"])
    fuel = {
        k: float(np.trapezoid(r["engine.fuel_rate"], r.t))
        for k, r in (("mvem", mvem), ("multicycle", multicycle))
    }
    return {
        "speed_max_deviation": float(np.max(np.abs(v_mc / v_mv - 1.0))) if seconds.size else 0.0,
        "fuel_mvem_g": 1e3 * fuel["mvem"],
        "fuel_multicycle_g": 1e3 * fuel["multicycle"],
        "fuel_deviation": fuel["multicycle"] / fuel["mvem"] - 1.0,
    }


def _launch(
    engine: str,
    throttle: float,
    grade: float,
    t_final: float,
    ctx: StudyContext,
    options: SolverOptions | None,
    plant: Any,
) -> Any:
    params = {"engine.w_idle": IDLE_RPM * RPM, **ctx.params}
    run = run_profile(
        PedalProfile(throttle=lambda _t: throttle),
        t_final,
        params=params,
        engine=engine,
        plant=plant,
        grade=grade,
        dt=0.1,
        options=options,
        record_dt=RECORD_DT if engine == "multicycle" else None,
    )
    return run.result


def _gear_numbers(res: Any) -> np.ndarray:
    return np.array([float(g) if g.isdigit() else 0.0 for g in res.mode("gearbox.gear")])


def _figures(ctx: StudyContext, runs: dict[str, Any]) -> list:
    mc, mv = runs["multicycle"], runs["mvem"]
    files = []
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(9, 11))
    ax[0].plot(mc.t, mc["engine.w"] / RPM, lw=0.6, label="actual (multi-cycle)")
    ax[0].step(mc.t, sampled_speed(mc) / RPM, where="post", lw=1.0, label="sampled per cycle")
    ax[0].plot(mv.t, mv["engine.w"] / RPM, "k--", lw=1.0, label="mean-value engine")
    ax[0].set_ylabel("engine speed [rpm]")
    ax[0].legend(loc="lower right")
    ax[1].plot(mc.t, m_s_to_kmh(mc["vehicle.v"]), label="multi-cycle")
    ax[1].plot(mv.t, m_s_to_kmh(mv["vehicle.v"]), "k--", label="mean-value")
    ax[1].set_ylabel("vehicle speed [km/h]")
    ax[1].legend(loc="lower right")
    ax[2].plot(mc.t, mc["vehicle.a"], lw=0.5, label="multi-cycle")
    ax[2].plot(mv.t, mv["vehicle.a"], "k--", label="mean-value")
    ax[2].set_ylabel("acceleration [m/s²]")
    ax[2].legend(loc="upper right")
    ax[3].plot(mc.t, mc["converter.pump.tau"], lw=0.5, label="pump (engine side)")
    ax[3].plot(mc.t, mc["converter.turbine.tau"], lw=0.8, label="turbine")
    ax[3].set_ylabel("shaft torque [N·m]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="upper right")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(f"WOT launch from rest, engine from {IDLE_RPM:.0f} rpm (thesis Figs. 5.5–5.7)")
    fig.tight_layout()
    files.append(ctx.save_figure(fig, "launch_wot.png"))

    zoom = (mc.t >= mc.t[-1] * 0.5) & (mc.t <= mc.t[-1] * 0.5 + 0.15)
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    ax[0].plot(mc.t[zoom], mc["engine.w"][zoom] / RPM, label="actual")
    ax[0].step(mc.t[zoom], sampled_speed(mc)[zoom] / RPM, where="post", label="sampled")
    ax[0].set_ylabel("engine speed [rpm]")
    ax[0].legend()
    ax[1].plot(mc.t[zoom], mc["converter.pump.tau"][zoom], label="pump")
    ax[1].plot(mc.t[zoom], mc["converter.turbine.tau"][zoom], label="turbine")
    ax[1].set_ylabel("shaft torque [N·m]")
    ax[1].legend()
    ax[2].plot(mc.t[zoom], mc["vehicle.a"][zoom])
    ax[2].set_ylabel("acceleration [m/s²]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle("150 ms of the launch: the firing pulses and what the converter passes")
    fig.tight_layout()
    files.append(ctx.save_figure(fig, "launch_zoom.png"))

    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    for key, label in (("uphill", "grade 6 %, WOT"), ("part_load", "flat, throttle 30 %")):
        for engine, style in (("multicycle", "-"), ("mvem", "--")):
            r = runs[f"{key}_{engine}"]
            ax[0].plot(r.t, m_s_to_kmh(r["vehicle.v"]), style, label=f"{label}, {engine}")
            ax[1].plot(r.t, r["engine.w"] / RPM, style, lw=0.6)
    ax[0].set_ylabel("vehicle speed [km/h]")
    ax[0].legend(fontsize=8)
    ax[1].set_ylabel("engine speed [rpm]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle("Uphill and part-load launches")
    fig.tight_layout()
    files.append(ctx.save_figure(fig, "launch_uphill_part_load.png"))
    return files


def _run(ctx: StudyContext) -> StudyOutput:
    t_final = 2.5 if ctx.quick else 20.0
    # quick: plain integrators (a cold CI machine would spend minutes compiling modes)
    mc_options = SolverOptions(rtol=1e-6, atol=1e-8, method="adams") if ctx.quick else None
    plant_mc, plant_mv = build_powertrain("multicycle"), build_powertrain("mvem")
    cases = {
        "": (1.0, 0.0),
        "uphill_": (1.0, GRADE_UPHILL),
        "part_load_": (PART_LOAD, 0.0),
    }
    runs: dict[str, Any] = {}
    for prefix, (throttle, grade) in cases.items():
        for engine, plant in (("multicycle", plant_mc), ("mvem", plant_mv)):
            ctx.progress(f"{prefix or 'flat_'}{engine}: {t_final:g} s")
            options = mc_options if engine == "multicycle" else None
            runs[f"{prefix}{engine}"] = _launch(
                engine, throttle, grade, t_final, ctx, options, plant
            )
    mc, mv = runs["multicycle"], runs["mvem"]
    ripple = ripple_by_gear(
        mc.t,
        mc["engine.theta"],
        mc["converter.pump.tau"],
        mc["converter.turbine.tau"],
        _gear_numbers(mc),
        mc["engine.w"],
    )
    files = _figures(ctx, runs)
    fig = ripple.plot()
    files.append(ctx.save_figure(fig, "ripple_by_gear.png"))
    keep = [
        "vehicle.v",
        "vehicle.a",
        "engine.w",
        "engine.theta",
        "converter.pump.tau",
        "converter.turbine.tau",
        "converter.w_t",
        "engine.fuel_rate",
    ]
    table = mc.to_dataframe()[keep]
    table["engine.w_sampled"] = sampled_speed(mc)
    table.to_csv(ctx.path("launch_multicycle.csv"))
    files.append(ctx.path("launch_multicycle.csv"))
    summary: dict[str, Any] = {
        "agreement_wot": agreement(mv, mc),
        "agreement_uphill": agreement(runs["uphill_mvem"], runs["uphill_multicycle"]),
        "agreement_part_load": agreement(runs["part_load_mvem"], runs["part_load_multicycle"]),
        "ripple_by_gear": ripple.to_dict(),
        "shifts_multicycle": [(e.t, e.after) for e in mc.events if e.path == "gearbox.gear"],
        "shifts_mvem": [(e.t, e.after) for e in mv.events if e.path == "gearbox.gear"],
        "max_engine_rpm_multicycle": float(np.max(mc["engine.w"]) / RPM),
        "energy_balance_residual_multicycle": mc.energy_balance().residual,
        "energy_balance_residual_mvem": mv.energy_balance().residual,
        "real_time_factor_multicycle": mc.real_time_factor,
        "quick": ctx.quick,
    }
    files.append(ctx.save_json(summary, "summary.json"))
    a = summary["agreement_wot"]
    ctx.progress(
        f"WOT: speed within {100 * a['speed_max_deviation']:.1f} % after 2 s, fuel "
        f"{100 * a['fuel_deviation']:+.1f} %; ripple attenuation "
        + ", ".join(f"gear {r.gear}: {r.attenuation_db:.0f} dB" for r in ripple.rows)
    )
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="launch-multicycle",
    title="WOT, uphill and part-load launches with the crank-angle engine (MVEM overlaid)",
    reproduces="thesis Chapter 5, Figs. 5.5-5.7; the converter as a filter of firing pulses",
    run=_run,
)
