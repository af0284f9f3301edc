"""Figures of the driveline analysis (matplotlib, imported lazily): gain per gear, linear
tip-in and the damping map of the mechanical modes."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ptctrl.analysis.driveline_modes.results import DrivelineAnalysis


def bode_figure(analysis: DrivelineAnalysis) -> Figure:
    """The figure of :meth:`DrivelineAnalysis.plot_bode
    <ptctrl.analysis.driveline_modes.DrivelineAnalysis.plot_bode>`."""
    from matplotlib.figure import Figure

    gears = analysis.gears
    cols = 2 if len(gears) > 1 else 1
    rows = (len(gears) + cols - 1) // cols
    fig = Figure(figsize=(5.2 * cols, 3.4 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True)).ravel()
    styles = {"locked": ("C3", "-"), "open": ("C0", "--")}
    for ax, gear in zip(axes, gears, strict=False):
        for lockup in analysis.lockup_states:
            case = analysis.cases.get((gear, lockup))
            if case is None:
                continue
            color, ls = styles.get(lockup, ("k", ":"))
            fr = case.response
            ax.semilogx(fr.frequency_hz, fr.magnitude_db, color=color, ls=ls, label=f"{lockup}")
            s = case.shuffle
            if s is not None:
                g = float(np.interp(s.frequency_hz, fr.frequency_hz, fr.magnitude_db))
                ax.plot(s.frequency_hz, g, "o", color=color, ms=5, mfc="none")
        ax.set_title(
            f"gear {gear} ({analysis.case(gear, analysis.lockup_states[0]).speed_kmh:g} km/h)"
        )
        ax.set_ylabel("|a / τ_e| [dB re 1 m/s² per N·m]", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(title="converter", fontsize=8, title_fontsize=8)
    for ax in axes[len(gears) :]:
        ax.set_visible(False)
    for ax in axes[-cols:]:
        ax.set_xlabel("frequency [Hz]")
    fig.suptitle("Engine torque → vehicle acceleration (circles: first torsional mode)")
    fig.tight_layout()
    return fig


def tip_in_figure(analysis: DrivelineAnalysis, step: float = 10.0, duration: float = 3.0) -> Figure:
    """The figure of :meth:`DrivelineAnalysis.plot_tip_in
    <ptctrl.analysis.driveline_modes.DrivelineAnalysis.plot_tip_in>`."""
    from matplotlib.figure import Figure

    responses = analysis.tip_in_responses(duration)
    gears = analysis.gears
    cols = 2 if len(gears) > 1 else 1
    rows = (len(gears) + cols - 1) // cols
    fig = Figure(figsize=(5.2 * cols, 2.8 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True)).ravel()
    styles = {"locked": ("C3", "-"), "open": ("C0", "--")}
    for ax, gear in zip(axes, gears, strict=False):
        for lockup in analysis.lockup_states:
            if (gear, lockup) not in responses:
                continue
            t, a = responses[(gear, lockup)]
            color, ls = styles.get(lockup, ("k", ":"))
            ax.plot(t, step * a, color=color, ls=ls, label=lockup)
        ax.set_title(f"gear {gear}", fontsize=9)
        ax.set_ylabel("Δa [m/s²]")
        ax.grid(True, alpha=0.3)
        ax.legend(title="converter", fontsize=8, title_fontsize=8)
    for ax in axes[len(gears) :]:
        ax.set_visible(False)
    for ax in axes[-cols:]:
        ax.set_xlabel("time after the step [s]")
    fig.suptitle(f"Tip-in: engine torque +{step:g} N·m (linear models)")
    fig.tight_layout()
    return fig


def modes_figure(analysis: DrivelineAnalysis) -> Figure:
    """The figure of :meth:`DrivelineAnalysis.plot_modes
    <ptctrl.analysis.driveline_modes.DrivelineAnalysis.plot_modes>`."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    markers = dict(zip(analysis.gears, "os^D", strict=False))
    colors = {"locked": "C3", "open": "C0"}
    for (gear, lockup), case in analysis.cases.items():
        modes = case.mechanical_modes()
        ax.scatter(
            [m.frequency_hz for m in modes],
            [m.damping_ratio for m in modes],
            marker=markers.get(gear, "o"),
            facecolors="none",
            edgecolors=colors.get(lockup, "k"),
            s=30,
        )
        s = case.shuffle
        if s is not None:
            ax.scatter(
                s.frequency_hz,
                s.damping_ratio,
                marker=markers.get(gear, "o"),
                color=colors.get(lockup, "k"),
                s=40,
                label=f"gear {gear}, {lockup}",
            )
        d = case.response_mode
        if d is not None and d is not s:
            ax.scatter(d.frequency_hz, d.damping_ratio, marker="x", color=colors.get(lockup, "k"))
    ax.set_xscale("log")
    ax.axvspan(1.0, 10.0, color="0.9", zorder=0)
    ax.set_xlabel("natural frequency [Hz]")
    ax.set_ylabel("damping ratio ζ")
    ax.set_ylim(0.0, 1.05)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(
        fontsize=7,
        ncol=2,
        title="filled: first torsional mode; ×: tip-in mode",
        title_fontsize=7,
    )
    ax.set_title("Oscillatory mechanical modes")
    fig.tight_layout()
    return fig
