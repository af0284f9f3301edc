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
# # Converter damping design
#
# How well does the torque converter isolate the driveline from torque disturbances, and
# what does a blade angle do to that? This notebook
#
# 1. computes the converter's damping characteristics in its three regimes of thesis
#    §3.3 (torque multiplication, coupling, reverse flow) from exact linearizations of the
#    symbolic plant: modes, and the gain and phase of the four transfer functions
#    normalised by a rigid driveline `G₀ = 1/(J₀ s)`;
# 2. checks the linear models against the hybrid nonlinear converter (steps and sine
#    sweeps);
# 3. changes the turbine exit blade angle and shows what moves: the operating points,
#    the modes and the gain diagrams.
#
# Everything comes from `ptctrl.analysis.converter_damping.converter_damping`, the
# function behind `ptctrl report damping`. Run it as a notebook (jupytext pairs it with
# an `.ipynb`) or as a script; `PTCTRL_QUICK=1` makes it short (CI).

# %% tags=["parameters"]
import os

#: Short run: a coarse sine sweep for the validation and three blade angles.
QUICK = os.environ.get("PTCTRL_QUICK", "0") == "1"
#: The blade angle to vary, by parameter path, and its values [deg] (Table 3.1: −59.04°).
BLADE = "converter.alpha_t"
BLADE_ANGLES_DEG = (
    [-65.0, -59.04, -53.0] if QUICK else [-68.0, -65.0, -62.0, -59.04, -56.0, -53.0, -50.0]
)
#: Frequency grid of the gain diagrams [rad/s].
OMEGA_RANGE = (0.1, 1000.0)

# %%
# ruff: noqa: E402
# (a notebook: its imports follow the parameter cell)
import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ptctrl.analysis.converter_damping import CONVERTER_MODES, converter_damping

omega = np.logspace(np.log10(OMEGA_RANGE[0]), np.log10(OMEGA_RANGE[1]), 200 if QUICK else 400)

# %% [markdown]
# ## The nominal converter: modes and gain diagrams
#
# `converter_damping` trims the three operating points of thesis Table 3.2 (the
# multiplication point with the shaft torques held, the coupling and reverse points
# with the shaft speeds held), linearizes the hybrid converter between two torque
# sources in each — stator locked in multiplication, free in the other two — and forms
# `Gpp, Gtp, Gpt, Gtt` as thesis Table 3.2 defines them (first index: the speed that
# responds; second: where the disturbance torque enters, so `Gtp = w_t/τ_p`; the thesis
# prose words the cross channels the other way round).

# %%
nominal = converter_damping(omega=omega, quick=QUICK, validate=True)
print(f"J0 = {nominal.normalisation_inertia:.4f} kg·m² ({nominal.normalisation_label})")


def mode_table(analysis):
    rows = []
    for label, regime in analysis.modes.items():
        for m in regime.modes():
            rows.append(
                {
                    "regime": label,
                    "natural frequency [rad/s]": m.natural_frequency,
                    "frequency [Hz]": m.frequency_hz,
                    "damping ratio": m.damping_ratio,
                }
            )
    return pd.DataFrame(rows)


mode_table(nominal).round(3)

# %% [markdown]
# Most modes are real (damping ratio 1): the fluid coupling is strongly dissipative. The
# free stator of the coupling and reverse regimes adds a pole at the origin (between two
# torque sources the converter's total angular momentum integrates the net torque) and,
# in the coupling regime, an oscillatory pair.

# %%
fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
for j, label in enumerate(CONVERTER_MODES):
    regime = nominal.modes[label]
    for name, channel in regime.channels.items():
        r = channel.response
        axes[0, j].semilogx(r.omega, r.magnitude_db, label=name)
        axes[1, j].semilogx(r.omega, np.degrees(r.phase), label=name)
    axes[0, j].axhline(0.0, color="k", lw=0.8, ls=":")
    axes[0, j].set_title(label)
    axes[1, j].set_xlabel("ω [rad/s]")
    for ax in axes[:, j]:
        ax.grid(True, which="both", alpha=0.3)
axes[0, 0].set_ylabel("|G/G₀| [dB]")
axes[1, 0].set_ylabel("phase [deg]")
axes[0, 0].legend(loc="lower left")
fig.suptitle("Converter damping: normalised Bode diagrams (nominal Table 3.1 converter)")
fig.tight_layout()
plt.show()

# %% [markdown]
# Below 0 dB the converter damps a disturbance better than a rigid driveline of the
# same total inertia. The cross channels `Gtp` and `Gpt` fall off with frequency — the
# fluid coupling is a low-pass filter between pump and turbine — while the direct
# channels tend to `J₀/I_p` and `J₀/I_t` at high frequency: the shaft that is hit has
# only its own inertia.
#
# ## Do the linear models hold?
#
# The same call stepped each input by 1 % and swept a sine through the swept channel
# on the *hybrid nonlinear* converter (the stator clutch may lock and unlock). The
# largest step error and the largest gain difference over the checked sweep points:

# %%
print(f"largest step-response error: {nominal.max_step_error():.2%}")
print(f"largest sine-sweep gain difference: {nominal.max_sweep_difference_db():.2f} dB")

fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
for ax, label in zip(axes, CONVERTER_MODES, strict=True):
    regime = nominal.modes[label]
    channel = regime.channels[regime.sweep_channel]
    ax.semilogx(channel.response.frequency_hz, channel.response.magnitude_db, label="linear")
    rows = pd.DataFrame(regime.sweep_rows())
    if not rows.empty:
        ax.semilogx(rows["frequency_hz"], rows["nonlinear_gain_db"], "o", label="nonlinear sweep")
    ax.set_title(f"{label}: {regime.sweep_channel}")
    ax.set_xlabel("f [Hz]")
    ax.grid(True, which="both", alpha=0.3)
axes[0].set_ylabel("|G/G₀| [dB]")
axes[0].legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Changing a blade angle
#
# The turbine exit angle `alpha_t` sets how much the turbine turns the flow: it moves the
# stall torque ratio and the coupling point (see the `tc-sensitivity` study and the
# `converter_blade_angles` sweep). Here: what it does to the dynamics. The linear analysis
# alone (no validation) takes a fraction of a second per angle.

# %%
runs = {}
for angle in BLADE_ANGLES_DEG:
    runs[angle] = converter_damping({BLADE: math.radians(angle)}, omega=omega, validate=False)

points = pd.DataFrame(
    [
        {"angle [deg]": a, "regime": label, **r.modes[label].point_values()}
        for a, r in runs.items()
        for label in CONVERTER_MODES
    ]
)
points.round(3)

# %% [markdown]
# In torque multiplication the shaft torques are held, so the angle moves the speeds; in
# the coupling and reverse regimes the speeds are held, so it moves the torques the
# converter passes. The modes follow:

# %%
modes = pd.concat(
    [mode_table(r).assign(**{"angle [deg]": a}) for a, r in runs.items()], ignore_index=True
)
moving = modes[modes["natural frequency [rad/s]"] > 1e-6]

fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
for ax, label in zip(axes, CONVERTER_MODES, strict=True):
    sub = moving[moving["regime"] == label]
    order = sub.groupby("angle [deg]").cumcount()
    for k in sorted(order.unique()):
        part = sub[order == k]
        ax.semilogy(
            part["angle [deg]"], part["natural frequency [rad/s]"], "o-", label=f"mode {k + 1}"
        )
    ax.set_title(label)
    ax.set_xlabel(f"{BLADE.split('.')[-1]} [deg]")
    ax.grid(True, which="both", alpha=0.3)
axes[0].set_ylabel("natural frequency [rad/s]")
axes[0].legend()
fig.suptitle("Converter modes against the blade angle")
fig.tight_layout()
plt.show()

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
colors = plt.cm.viridis(np.linspace(0, 1, len(runs)))
for ax, label in zip(axes, CONVERTER_MODES, strict=True):
    for color, (angle, r) in zip(colors, runs.items(), strict=True):
        response = r.modes[label].channels["Gtp"].response
        ax.semilogx(response.omega, response.magnitude_db, color=color, label=f"{angle:g}°")
    ax.axhline(0.0, color="k", lw=0.8, ls=":")
    ax.set_title(f"{label}: Gtp (pump torque → turbine speed)")
    ax.set_xlabel("ω [rad/s]")
    ax.grid(True, which="both", alpha=0.3)
axes[0].set_ylabel("|G/G₀| [dB]")
axes[0].legend(title=BLADE.split(".")[-1], fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## What changed
#
# The numbers below are read off the runs above (they follow the parameter cell: change
# `BLADE` to `"converter.alpha_s"` for the stator exit angle).

# %%
lo, hi = min(runs), max(runs)
for label in CONVERTER_MODES:
    f_lo = [
        m.natural_frequency for m in runs[lo].modes[label].modes() if m.natural_frequency > 1e-6
    ]
    f_hi = [
        m.natural_frequency for m in runs[hi].modes[label].modes() if m.natural_frequency > 1e-6
    ]
    peak_lo = runs[lo].modes[label].channels["Gtp"].response.magnitude_db.max()
    peak_hi = runs[hi].modes[label].channels["Gtp"].response.magnitude_db.max()
    print(
        f"{label:15s} modes {np.round(f_lo, 1)} → {np.round(f_hi, 1)} rad/s; "
        f"peak |Gtp/G₀| {peak_lo:+.2f} → {peak_hi:+.2f} dB  ({lo:g}° → {hi:g}°)"
    )
