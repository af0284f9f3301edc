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
# # Throttle MPC tuning: weights against tracking, fuel and jerk
#
# The throttle MPC of `ptctrl.mpc` chooses throttle and brake over a 2 s preview of the
# drive cycle, minimising a weighted sum of speed error, fuel, jerk and pedal activity
# (`ptctrl.mpc.problem.Weights`). Gears and the lock-up clutch come from the same
# schedules as the rule-based baseline, so the comparison isolates the pedal strategy.
#
# This notebook drives the mean-value-engine powertrain over a segment of the UDDS with
# several weight sets and plots the trade-off between the three KPIs a calibration
# engineer argues about: speed tracking (RMS error), fuel, and ride comfort (RMS jerk),
# with the baseline driver as the reference point. `PTCTRL_QUICK=1` makes it short (CI).

# %% tags=["parameters"]
import os

#: Short run: a 10 s launch and three weight sets (else a minute and a grid of eleven).
QUICK = os.environ.get("PTCTRL_QUICK", "0") == "1"
#: Cycle segment: name, start [s], duration [s]. UDDS 400 s: the car waits, launches at
#: 402 s, reaches 48 km/h and stops at 428 s; the next trip starts at 447 s.
CYCLE, START, DURATION = "udds", 400.0, (10.0 if QUICK else 60.0)
#: Weight sets to compare: changes to the default `Weights` (empty: the default).
if QUICK:
    WEIGHT_SETS = [{}, {"fuel": 8.0}, {"jerk": 0.2}]
else:
    WEIGHT_SETS = [
        *({"fuel": f, "jerk": j} for f in (0.5, 2.0, 8.0) for j in (0.005, 0.02, 0.2)),
        {"speed": 16.0, "terminal_speed": 16.0},
        {"speed": 1.0, "terminal_speed": 1.0},
    ]
#: Compile the MPC's stage functions (fast per sample, but one compilation per weight
#: set); False runs CasADi's virtual machine (same numbers, no start-up cost).
JIT = False

# %%
# ruff: noqa: E402
# (a notebook: its imports follow the parameter cell)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ptctrl.cycles import load_cycle
from ptctrl.mpc.problem import MpcProblem, Weights
from ptctrl.mpc.throttle_mpc import ThrottleMpc
from ptctrl.powertrain import build_powertrain, run_cycle

cycle = load_cycle(CYCLE).segment(START, DURATION)
plant = build_powertrain("mvem")  # built once: every run reuses its compiled functions
base_problem = MpcProblem(horizon=20, sample_time=0.1, solver_options={"jit": JIT})
print(base_problem.weights)

# %% [markdown]
# ## The runs
#
# Every run starts from the same standstill (engine idling in first gear, brake held) and
# uses the same plant. `label` names the weights that differ from the default.


# %%
def label_of(changes):
    """The weights that differ from the default, e.g. ``"fuel=8"``."""
    default = Weights()
    differ = {k: v for k, v in changes.items() if getattr(default, k) != v}
    return ", ".join(f"{k}={v:g}" for k, v in differ.items()) or "default weights"


runs = {"baseline driver": run_cycle(cycle, plant=plant, dt=0.1)}
fallbacks = {}
for changes in WEIGHT_SETS:
    mpc = ThrottleMpc(cycle, base_problem.with_weights(**changes))
    runs[label_of(changes)] = run_cycle(cycle, plant=plant, controller=mpc, dt=0.1)
    fallbacks[label_of(changes)] = dict(mpc.fallbacks)


def launch_delay(r, threshold_kmh=1.0):
    """How much later than the trace the car first exceeds ``threshold_kmh`` [s]."""
    res = r.run.result
    moving = np.flatnonzero(res["vehicle.v"] * 3.6 > threshold_kmh)
    trace = np.flatnonzero(cycle.speed_kmh > threshold_kmh)
    if not (moving.size and trace.size):
        return float("nan")
    return float(res.t[moving[0]] - cycle.time[trace[0]])


kpis = pd.DataFrame(
    [
        {
            "controller": name,
            "fuel [g]": r.kpis.fuel_g,
            "speed RMS error [km/h]": r.kpis.speed_rms_error_kmh,
            "speed max error [km/h]": r.kpis.speed_max_error_kmh,
            "jerk RMS [m/s³]": r.kpis.jerk_rms_m_s3,
            "launch delay [s]": launch_delay(r),
            "shifts": r.kpis.shifts,
        }
        for name, r in runs.items()
    ]
).set_index("controller")
print("MPC fallbacks:", fallbacks)
kpis.round(3)

# %% [markdown]
# ## Speed, throttle and acceleration
#
# What to look for: how early each controller leaves the standstill and how hard it
# steps into the throttle to catch the trace (the launch dominates the jerk KPI), how
# closely it follows the trace once moving, and how it anticipates the deceleration it
# sees in its preview. The baseline driver is a PI on the speed error with a
# feed-forward of the previewed acceleration.

# %%
fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
axes[0].plot(cycle.time, cycle.speed_kmh, "k--", lw=1, label="cycle")
for name, r in runs.items():
    res = r.run.result
    style = {"color": "0.5", "lw": 1.0} if name == "baseline driver" else {"lw": 1.2}
    axes[0].plot(res.t, res["vehicle.v"] * 3.6, label=name, **style)
    axes[1].plot(res.t, res["engine.throttle"], **style)
    axes[2].plot(res.t, res["vehicle.a"], **style)
axes[0].set_ylabel("speed [km/h]")
axes[1].set_ylabel("throttle [1]")
axes[2].set_ylabel("acceleration [m/s²]")
axes[2].set_xlabel("time [s]")
axes[0].legend(fontsize=8, ncol=2)
for ax in axes:
    ax.grid(True, alpha=0.3)
fig.suptitle(f"Throttle MPC weight sets on {cycle.name}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## The trade-off
#
# Each point is one run: fuel against tracking error, with the RMS jerk as the marker
# size. Points towards the lower left are better in both; the weights choose where on
# the front a calibration sits.

# %%
fig, ax = plt.subplots(figsize=(7, 5))
jerk = kpis["jerk RMS [m/s³]"]
sizes = 40 + 400 * (jerk - jerk.min()) / max(float(jerk.max() - jerk.min()), 1e-9)
for (name, row), size in zip(kpis.iterrows(), sizes, strict=True):
    marker = "s" if name == "baseline driver" else "o"
    ax.scatter(row["speed RMS error [km/h]"], row["fuel [g]"], s=size, marker=marker, alpha=0.7)
    ax.annotate(name, (row["speed RMS error [km/h]"], row["fuel [g]"]), fontsize=8,
                xytext=(4, 4), textcoords="offset points")  # fmt: skip
ax.set_xlabel("speed RMS error [km/h]")
ax.set_ylabel("fuel [g]")
ax.set_title("Fuel against tracking (marker size: RMS jerk)")
ax.grid(True, alpha=0.3)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Reading the table
#
# Relative to the default weights, each weight set moves the KPIs as follows (computed
# from the runs above; negative is better). Note that the jerk *weight* penalises the
# jerk the MPC's model predicts over its horizon, while the jerk *KPI* is measured on the
# plant over the whole run, launch and gear shifts included: the two need not move
# together, which is exactly what such a sweep is for.

# %%
reference = kpis.loc["default weights"] if "default weights" in kpis.index else kpis.iloc[1]
change = (kpis.drop(index="baseline driver") - reference)[
    ["fuel [g]", "speed RMS error [km/h]", "jerk RMS [m/s³]", "launch delay [s]"]
]
print(change.round(3).to_string())
best = {
    col: kpis[col].idxmin() for col in ("fuel [g]", "speed RMS error [km/h]", "jerk RMS [m/s³]")
}
for col, name in best.items():
    print(f"lowest {col}: {name}")
print(f"\ndefault weights: {Weights()}")
