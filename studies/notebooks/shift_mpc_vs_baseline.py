# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Shift strategy on a drive cycle: the baseline schedule and its settings
#
# A shift strategy decides *when* the automatic gearbox changes gear. The rule-based
# baseline of ptctrl (`ptctrl.controllers.ShiftSchedule`) upshifts at the vehicle speeds
# of thesis Table 3.3 (15, 30 and 50 km/h) and downshifts a *hysteresis* lower, with a
# minimum *dwell* time between two shifts. Those two settings decide whether a car
# cruising near a threshold hunts between two gears, how long the engine lugs at low
# speed in a high gear, and how many shift transients (torque dips, jerk) a cycle costs.
#
# This notebook drives the mean-value-engine powertrain over a UDDS segment whose speed
# swings around the 2–3 threshold, with the baseline driver on the pedals and several
# schedule settings, and compares shifts, fuel, tracking and jerk. The last section says
# what the shift-MPC comparison adds. `PTCTRL_QUICK=1` makes it short (CI).

# %% tags=["parameters"]
import os

#: Short run: a 40 s segment and three hysteresis settings (else two minutes and a grid).
QUICK = os.environ.get("PTCTRL_QUICK", "0") == "1"
#: Cycle segment: name, start [s], duration [s]. UDDS from 18 s: launch at 20 s, then the
#: speed swings between about 24 and 40 km/h, around the 30 km/h 2–3 threshold.
CYCLE, START, DURATION = "udds", 18.0, (40.0 if QUICK else 120.0)
#: Schedule settings to compare: downshift hysteresis [km/h] and minimum dwell [s].
if QUICK:
    SETTINGS = [(1.0, 1.5), (5.0, 1.5), (10.0, 1.5)]
else:
    SETTINGS = [(h, d) for h in (1.0, 2.5, 5.0, 7.5, 10.0) for d in (0.5, 1.5, 3.0)]
#: Controller sample period [s].
DT = 0.1

# %%
# ruff: noqa: E402
# (a notebook: its imports follow the parameter cell)
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ptctrl.controllers import ShiftSchedule
from ptctrl.cycles import load_cycle
from ptctrl.powertrain import baseline_controller, build_powertrain, default_parameters, run_cycle

cycle = load_cycle(CYCLE).segment(START, DURATION)
plant = build_powertrain("mvem")  # built once: every run reuses its compiled functions
params = default_parameters("mvem")
print(ShiftSchedule())

# %% [markdown]
# ## The runs
#
# Every run starts from the same standstill; only the schedule differs (the driver, the
# lock-up schedule and the engine calibration are the baseline's).


# %%
def label_of(hysteresis, dwell):
    return f"hysteresis {hysteresis:g} km/h, dwell {dwell:g} s"


runs = {}
for hysteresis, dwell in SETTINGS:
    controller = replace(
        baseline_controller(cycle, params),
        shift=ShiftSchedule(hysteresis_kmh=hysteresis, min_dwell_s=dwell),
    )
    runs[(hysteresis, dwell)] = run_cycle(cycle, plant=plant, controller=controller, dt=DT)


def time_in_gear(r):
    res = r.run.result
    gears = np.asarray(res.mode("gearbox.gear")).astype(str)
    dt = np.diff(res.t, append=res.t[-1])
    return {f"t in gear {g} [s]": float(dt[gears == g].sum()) for g in ("1", "2", "3", "4")}


kpis = pd.DataFrame(
    [
        {
            "hysteresis [km/h]": h,
            "dwell [s]": d,
            "shifts": r.kpis.shifts,
            "fuel [g]": r.kpis.fuel_g,
            "fuel [L/100 km]": r.kpis.fuel_l_per_100km,
            "speed RMS error [km/h]": r.kpis.speed_rms_error_kmh,
            "jerk RMS [m/s³]": r.kpis.jerk_rms_m_s3,
            **time_in_gear(r),
        }
        for (h, d), r in runs.items()
    ]
)
kpis.round(3)

# %% [markdown]
# ## Gears along the cycle
#
# The gear traces show the hunting directly: with a small hysteresis the schedule
# downshifts as soon as the speed dips below the threshold and upshifts again on the
# next rise; the dwell time limits how fast that can repeat. The engine speed shows the
# price of a large hysteresis: the engine stays in the higher gear at lower speed.

# %%
fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
axes[0].plot(cycle.time, cycle.speed_kmh, "k--", lw=1, label="cycle")
for threshold in ShiftSchedule().upshift_kmh:
    axes[0].axhline(threshold, color="0.7", lw=0.8, ls=":")
for (h, d), r in runs.items():
    res = r.run.result
    axes[0].plot(res.t, res["vehicle.v"] * 3.6, lw=1.0, label=label_of(h, d))
    axes[1].step(res.t, res.mode("gearbox.gear").astype(int), where="post", lw=1.2)
    axes[2].plot(res.t, res["engine.w"] * 30 / np.pi, lw=1.0)
axes[1].set_yticks([1, 2, 3, 4])
axes[0].set_ylabel("speed [km/h]")
axes[1].set_ylabel("gear")
axes[2].set_ylabel("engine [rpm]")
axes[2].set_xlabel("time [s]")
axes[0].legend(fontsize=7, ncol=2)
for ax in axes:
    ax.grid(True, alpha=0.3)
fig.suptitle(f"Baseline shift schedule settings on {cycle.name} (dotted: upshift speeds)")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## The KPIs against the settings

# %%
columns = ["shifts", "fuel [g]", "speed RMS error [km/h]", "jerk RMS [m/s³]"]
fig, axes = plt.subplots(1, len(columns), figsize=(14, 3.4))
for ax, column in zip(axes, columns, strict=True):
    for dwell, group in kpis.groupby("dwell [s]"):
        ax.plot(group["hysteresis [km/h]"], group[column], "o-", label=f"dwell {dwell:g} s")
    ax.set_xlabel("hysteresis [km/h]")
    ax.set_title(column)
    ax.grid(True, alpha=0.3)
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %%
most, least = kpis["shifts"].idxmax(), kpis["shifts"].idxmin()
for which, row in (("most", kpis.loc[most]), ("fewest", kpis.loc[least])):
    print(
        f"{which} shifts: {int(row['shifts'])} with hysteresis {row['hysteresis [km/h]']:g} km/h, "
        f"dwell {row['dwell [s]']:g} s — {row['fuel [g]']:.2f} g fuel, "
        f"jerk RMS {row['jerk RMS [m/s³]']:.3f} m/s³"
    )

# %% [markdown]
# ## What the shift MPC adds
#
# The schedule above only looks at the current speed. A shift MPC chooses the gear (and
# the lock-up) over a preview of the cycle, trading the fuel of each gear's engine
# operating point against the cost of a shift, subject to the engine's speed and
# full-load limits. Compared on this segment, it is expected to show:
#
# - fewer shifts than a small hysteresis without the lugging of a large one, because it
#   sees whether a dip below the threshold is followed by a rise;
# - where on the fuel axis a preview-based gear choice lands relative to the best
#   schedule setting of this notebook (the `fuel [g]` column), at equal tracking;
# - the solve time per sample of the integer decision.
#
# This notebook uses the controllers that `ptctrl.controllers` ships today; when
# `ptctrl.mpc` provides a shift MPC with the `Controller` protocol, it runs in the same
# loop (`run_cycle(cycle, plant=plant, controller=..., dt=DT)`) and adds one row to the
# table and one trace to each plot.
