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
# # Shift MPC on a drive cycle vs the baseline
#
# The rule-based baseline of ptctrl shifts at the vehicle speeds of thesis Table 3.3 and
# engages the lock-up clutch by its own schedule; the PI driver works the pedals. The
# shift MPC (`ptctrl.mpc.shift_mpc.ShiftMpc`) decides the gear (1–4) and the lock-up
# jointly over a 30 s preview of the cycle: every admissible gear and lock-up sequence
# with at most `max_shifts` gear changes is evaluated exactly on the quasi-static model
# (a recursion over gear, lock-up and shifts used, the same costs as the offline dynamic
# programme: fuel, a fuel-equivalent penalty per shift and per lock-up switch, a jerk
# proxy per shift; engine speed within idle … limiter and torque within the full-load
# curve as constraints). The throttle and brake come from one warm-started real-time
# iteration of the throttle-MPC problem with the planned gears as stage parameters, and
# the lock-up clutch is engaged by slip control on the converter model.
#
# This notebook drives the mean-value-engine powertrain over a UDDS segment with the
# baseline and with the shift MPC, and — as the best the gear planner could do with the
# same pedals — the offline DP optimum of the gear and lock-up sequence replayed with the
# shift MPC's throttle MPC. It compares fuel, tracking, jerk, shifts and solve time, and
# looks at one preview plan. `PTCTRL_QUICK=1` makes it short (CI).

# %% tags=["parameters"]
import os

#: Short run: the first launches of the UDDS and one shift-MPC setting (else five minutes
#: of the cycle and one and two shifts per preview).
QUICK = os.environ.get("PTCTRL_QUICK", "0") == "1"
#: Cycle segment: name, start [s], duration [s]. UDDS from 0 s: idle, a launch at 20 s to
#: 50 km/h and a stop at 125 s (quick: up to 60 s, into the 2–3 region), then two trips.
CYCLE, START, DURATION = "udds", 0.0, (60.0 if QUICK else 300.0)
#: Shift-MPC settings to compare: most gear changes per preview sequence.
MAX_SHIFTS = [2] if QUICK else [1, 2]
#: Controller sample period [s].
DT = 0.1

# %%
# ruff: noqa: E402
# (a notebook: its imports follow the parameter cell)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ptctrl.cycles import load_cycle
from ptctrl.mpc.dp import optimal_gears
from ptctrl.mpc.quasi_static import cached_model
from ptctrl.mpc.shift_mpc import ShiftMpc, ShiftMpcSettings
from ptctrl.powertrain import build_powertrain, default_parameters, run_cycle

cycle = load_cycle(CYCLE).segment(START, DURATION)
plant = build_powertrain("mvem")  # built once: every run reuses its compiled functions
params = default_parameters("mvem")
model = cached_model(params)  # quasi-static maps, shared by the planner and the DP
print(ShiftMpcSettings())

# %% [markdown]
# ## The runs
#
# Every run starts from the same standstill on the same plant. The DP optimum is
# computed offline over the whole segment on the quasi-static model (it knows the entire
# cycle in advance); its replay uses the shift MPC's throttle MPC and lock-up command,
# so only the gear and lock-up decisions differ from the shift MPC.

# %%
runs = {"baseline": run_cycle(cycle, plant=plant, params=params, dt=DT)}
controllers = {}
for m in MAX_SHIFTS:
    label = f"shift MPC (max {m} shifts)"
    controllers[label] = ShiftMpc(cycle, ShiftMpcSettings(max_shifts=m), params=params, model=model)
dp_plan = optimal_gears(cycle, model=model)
controllers["DP gears + throttle MPC"] = ShiftMpc(cycle, params=params, model=model, replay=dp_plan)
for label, ctrl in controllers.items():
    runs[label] = run_cycle(cycle, plant=plant, params=params, controller=ctrl, dt=DT)


def step_ms(r, q):
    """Percentile ``q`` of the controller's wall time per step [ms]."""
    return 1e3 * float(np.percentile(r.run.step_time_s, q))


def fuel_used_g(res):
    """Cumulative fuel [g] along a run (trapezoidal integral of the fuel rate)."""
    rate = res["engine.fuel_rate"]
    return 1e3 * np.r_[0.0, np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(res.t))]


kpis = pd.DataFrame(
    [
        {
            "controller": label,
            "fuel [g]": r.kpis.fuel_g,
            "fuel [L/100 km]": r.kpis.fuel_l_per_100km,
            "speed RMS error [km/h]": r.kpis.speed_rms_error_kmh,
            "jerk RMS [m/s³]": r.kpis.jerk_rms_m_s3,
            "shifts": r.kpis.shifts,
            "step p50 [ms]": step_ms(r, 50),
            "step p99 [ms]": step_ms(r, 99),
        }
        for label, r in runs.items()
    ]
).set_index("controller")
kpis.round(3)

# %% [markdown]
# ## Speed, gear, lock-up, engine speed and fuel along the cycle
#
# The shift MPC upshifts early and engages the lock-up clutch wherever the engine can
# pull the car locked, so the engine runs at lower speed and higher load (better
# efficiency). It stays in a gear through a short dip that would make the schedule
# shift down and up again.

# %%
fig, axes = plt.subplots(5, 1, figsize=(10, 11), sharex=True)
axes[0].plot(cycle.time, cycle.speed_kmh, "k--", lw=1, label="cycle")
for label, r in runs.items():
    res = r.run.result
    axes[0].plot(res.t, res["vehicle.v"] * 3.6, lw=1.0, label=label)
    axes[1].step(res.t, res.mode("gearbox.gear").astype(int), where="post", lw=1.2)
    locked = np.asarray(res.mode("converter.lockup")) != "open"
    axes[2].step(res.t, locked.astype(int), where="post", lw=1.2)
    axes[3].plot(res.t, res["engine.w"] * 30 / np.pi, lw=0.9)
    axes[4].plot(res.t, fuel_used_g(res), lw=1.2)
axes[0].set_ylabel("speed [km/h]")
axes[1].set_ylabel("gear")
axes[1].set_yticks([1, 2, 3, 4])
axes[2].set_ylabel("lock-up closed")
axes[2].set_yticks([0, 1])
axes[3].set_ylabel("engine [rpm]")
axes[4].set_ylabel("fuel used [g]")
axes[4].set_xlabel("time [s]")
axes[0].legend(fontsize=8)
for ax in axes:
    ax.grid(True, alpha=0.3)
fig.suptitle(f"Shift MPC vs baseline on {cycle.name}")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## One preview plan
#
# At every sample the planner returns the cheapest admissible sequence over the next
# 30 s; only its first decision is applied and the plan is recomputed 0.1 s later. The
# plan below is the one at the first upshift after the launch.

# %%
label = f"shift MPC (max {MAX_SHIFTS[-1]} shifts)"
# the action of sample k is applied at k·DT (segment time); the plan of the sample
# before the first upshift
plans = [(k, a.info) for k, a in enumerate(runs[label].run.actions) if "gear_plan" in a.info]
gears = np.array([i["gear"] for _, i in plans])
j_up = next((j for j in range(1, len(plans)) if gears[j] > gears[j - 1]), 1)
k, info = plans[j_up - 1]
t0 = DT * k
t_plan = t0 + ShiftMpcSettings().costs.dt * np.arange(len(info["gear_plan"]) + 1)
fig, (ax_v, ax_g) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
ax_v.plot(t_plan, np.asarray(cycle.speed_at(t_plan)) * 3.6, "k", lw=1)
ax_v.set_ylabel("previewed speed [km/h]")
ax_g.stairs(info["gear_plan"], t_plan, baseline=None, label="planned gear")
ax_g.stairs(info["lockup_plan"], t_plan, baseline=None, label="planned lock-up (1 closed)")
ax_g.set_ylabel("gear / lock-up")
ax_g.set_xlabel("time [s]")
ax_g.legend(fontsize=8)
for ax in (ax_v, ax_g):
    ax.grid(True, alpha=0.3)
fig.suptitle(f"{label}: the preview plan at t = {t0:.1f} s")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Step time
#
# The planner (a recursion over 30 stages × 8 states × shifts used) and one real-time
# iteration of the throttle MPC run in every 0.1 s sample; the histogram shows the
# controller's wall time per step (the DP replay only solves the throttle MPC; the
# samples near 0 ms are the standstill, where the driver holds the car).

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for label, r in runs.items():
    if label == "baseline":
        continue
    ax.hist(1e3 * r.run.step_time_s, bins=60, alpha=0.5, label=label)
ax.set_xlabel("controller step [ms]")
ax.set_ylabel("samples")
ax.set_yscale("log")
ax.legend(fontsize=8)
ax.grid(True, alpha=0.3)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## What the numbers say

# %%
base = kpis.loc["baseline"]
dp = kpis.loc["DP gears + throttle MPC"]
for label in controllers:
    if label.startswith("DP"):
        continue
    row = kpis.loc[label]
    saving = 100 * (1 - row["fuel [L/100 km]"] / base["fuel [L/100 km]"])
    gap = 100 * (row["fuel [L/100 km]"] / dp["fuel [L/100 km]"] - 1)
    print(
        f"{label}: {saving:.1f} % less fuel than the baseline, {gap:+.1f} % from the DP "
        f"gears with the same pedals; jerk RMS {row['jerk RMS [m/s³]']:.2f} vs "
        f"{base['jerk RMS [m/s³]']:.2f} m/s³, {int(row['shifts'])} vs {int(base['shifts'])} "
        f"shifts, speed RMS error {row['speed RMS error [km/h]']:.2f} km/h, step p99 "
        f"{row['step p99 [ms]']:.1f} ms"
    )
# the whole cycles and the acceptance of issue 8: `ptctrl study run mpc-cycles --out DIR`
