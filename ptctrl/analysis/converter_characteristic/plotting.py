"""Figures of the characteristic and the sensitivity study (matplotlib, imported lazily)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.analysis.converter_characteristic.constants import PARAMETER_LABELS, THESIS_FIGURES
from ptctrl.errors import ParameterError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ptctrl.analysis.converter_characteristic.results import ConverterCharacteristic
    from ptctrl.analysis.converter_characteristic.sensitivity import SensitivityResult


def plot_characteristic(ch: ConverterCharacteristic) -> Figure:
    """The figure of :meth:`ConverterCharacteristic.plot
    <ptctrl.analysis.converter_characteristic.ConverterCharacteristic.plot>`."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    sr = ch.speed_ratio
    drive = sr < 1.0
    panels = (
        (axes[0, 0], ch.torque_ratio, "torque ratio TR = −τ_t/τ_p [-]"),
        (axes[0, 1], ch.capacity_factor, "capacity factor K = w_p/√|τ_p| [rad/s/√(N·m)]"),
        (axes[1, 0], ch.efficiency, "efficiency η [-]"),
    )
    styles = {"locked": ("C0", "stator locked"), "free": ("C1", "stator free")}
    for ax, y, label in panels:
        for segment in (drive, ~drive):
            if np.any(segment):
                ax.plot(sr[segment], y[segment], color="0.6", lw=1.0, zorder=1)
        for mode, (color, name) in styles.items():
            sel = ch.stator_mode == mode
            ax.plot(sr[sel & drive], y[sel & drive], ".", color=color, ms=4, label=name)
            if np.any(sel & ~drive):
                ax.plot(
                    sr[sel & ~drive],
                    y[sel & ~drive],
                    "x",
                    color=color,
                    ms=4,
                    label=f"{name}, reverse flow",
                )
        if math.isfinite(ch.coupling_point):
            ax.axvline(ch.coupling_point, color="k", ls=":", lw=1.0, label="coupling point")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(sr, ch.stator_torque, ".-", color="C2", ms=3, label="stator torque τ_s [N·m]")
    ax.plot(sr, ch.stator_speed, ".-", color="C3", ms=3, label="stator speed w_s [rad/s]")
    if math.isfinite(ch.coupling_point):
        ax.axvline(ch.coupling_point, color="k", ls=":", lw=1.0)
    ax.set_ylabel("stator")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("speed ratio SR = w_t/w_p [-]")
    cp = f"{ch.coupling_point:.4f}" if math.isfinite(ch.coupling_point) else "none"
    fig.suptitle(
        f"Converter characteristic at w_p = {ch.w_p:g} rad/s: stall TR "
        f"{ch.stall_torque_ratio:.3f}, stall K {ch.stall_capacity_factor:.2f}, "
        f"coupling point SR {cp}, peak η {ch.peak_efficiency:.3f}"
    )
    return fig


def plot_sensitivity(
    result: SensitivityResult, parameter: str, quantity: str | None = None
) -> Figure:
    """The figure of :meth:`SensitivityResult.plot
    <ptctrl.analysis.converter_characteristic.SensitivityResult.plot>`."""
    from matplotlib.figure import Figure

    i = result._index(parameter)
    name = result.parameters[i]
    quantities = ("efficiency", "capacity_factor") if quantity is None else (quantity,)
    for q in quantities:
        if q not in ("efficiency", "capacity_factor"):
            raise ParameterError(f"quantity must be 'efficiency' or 'capacity_factor', not {q!r}")
    fig = Figure(figsize=(5.5 * len(quantities), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(quantities)))
    labels = {
        "efficiency": "efficiency η [-]",
        "capacity_factor": "capacity factor K [rad/s/√(N·m)]",
    }
    colors = _level_colors(len(result.levels))
    for ax, q in zip(axes, quantities, strict=True):
        data = getattr(result, q)[i]
        nominal = getattr(result.nominal, q)
        for j, level in enumerate(result.levels):
            label = f"{level:+.0%}"
            if str(result.notes[i, j]).startswith("invalid parameter"):
                label += " (out of bounds)"
            elif not np.any(np.isfinite(data[j])):
                label += " (no steady state)"
            ax.plot(result.speed_ratio, data[j], color=colors[j], lw=1.2, label=label)
        ax.plot(result.speed_ratio, nominal, color="k", lw=2.0, label="nominal")
        ax.set_xlabel("speed ratio SR = w_t/w_p [-]")
        ax.set_ylabel(labels[q])
        ax.grid(True, alpha=0.3)
        fig_no = THESIS_FIGURES.get(name, (None, None))[0 if q == "efficiency" else 1]
        where = f" (cf. thesis Fig. 3.{fig_no})" if fig_no else ""
        ax.set_title(f"{PARAMETER_LABELS.get(name, name)}{where}", fontsize=10)
    axes[0].legend(fontsize=8, title="change")
    return fig


def _level_colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["coolwarm"]
    return [cmap(x) for x in np.linspace(0.0, 1.0, n)] if n > 1 else [cmap(0.0)]
