"""The torque converter as a filter: torque ripple on the pump vs the turbine shaft.

A four-stroke four-cylinder engine fires twice per crank revolution, so its torque
ripple sits at engine order 2 (the firing frequency ``f = 2·w/2π``), which sweeps with
the engine speed during a launch. The ripple is therefore measured by **order
analysis** rather than a fixed-frequency FFT: over each analysis window (a whole number
of engine cycles) the torque is fitted in the crank angle θ by a slow trend (a straight
line in time: the launch's mean torque changes) plus ``a·cos 2θ + b·sin 2θ``; the order-2
amplitude is ``√(a² + b²)``. The peak-to-peak ripple is that of the detrended signal.
Per gear, the windows of that gear (outside the shifts) are averaged.

Works on recorded signals only (compute, then plot): ``t`` [s], the crank angle [rad] and
the two shaft torques [N·m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ptctrl.units import rad_s_to_rpm

__all__ = ["GearRipple", "RippleTable", "order_amplitude", "ripple_by_gear"]

FIRING_ORDER = 2  # firings per crank revolution of a four-stroke four-cylinder engine


def order_amplitude(
    t: np.ndarray, theta: np.ndarray, torque: np.ndarray, order: float = FIRING_ORDER
) -> tuple[float, float]:
    """Amplitude [N·m] of engine order ``order`` and peak-to-peak of the detrended torque.

    Least squares of ``torque ≈ c0 + c1·t + a·cos(order·θ) + b·sin(order·θ)`` over the
    samples (``t`` [s], ``theta`` [rad]).
    """
    t, theta, torque = (np.asarray(v, dtype=float) for v in (t, theta, torque))
    if t.size < 8:
        raise ValueError("order analysis needs at least 8 samples")
    tc = t - t.mean()
    A = np.column_stack([np.ones_like(tc), tc, np.cos(order * theta), np.sin(order * theta)])
    coef, *_ = np.linalg.lstsq(A, torque, rcond=None)
    detrended = torque - A[:, :2] @ coef[:2]
    return float(math.hypot(coef[2], coef[3])), float(np.ptp(detrended))


@dataclass(frozen=True)
class GearRipple:
    """Ripple of one gear: mean over its analysis windows.

    Attributes
    ----------
    gear
        Gear number.
    windows
        Number of analysis windows (of ``cycles_per_window`` engine cycles).
    engine_rpm
        Mean engine speed over the windows [rpm].
    pump_order2, turbine_order2
        Firing-order amplitude on the pump and the turbine shaft [N·m].
    pump_peak_to_peak, turbine_peak_to_peak
        Peak-to-peak of the detrended torque [N·m].
    """

    gear: int
    windows: int
    engine_rpm: float
    pump_order2: float
    turbine_order2: float
    pump_peak_to_peak: float
    turbine_peak_to_peak: float

    @property
    def attenuation_db(self) -> float:
        """How far the turbine's firing-order ripple is below the pump's [dB]."""
        return 20.0 * math.log10(self.pump_order2 / self.turbine_order2)


@dataclass(frozen=True)
class RippleTable:
    """Ripple per gear (:func:`ripple_by_gear`)."""

    rows: tuple[GearRipple, ...]

    def to_dataframe(self):
        """One row per gear, with the attenuation in dB."""
        import pandas as pd

        return pd.DataFrame(
            [{**vars(r), "attenuation_db": r.attenuation_db} for r in self.rows]
        ).set_index("gear")

    def to_dict(self) -> list[dict[str, float]]:
        """JSON-able rows."""
        return [{**vars(r), "attenuation_db": r.attenuation_db} for r in self.rows]

    def plot(self):
        """Bar chart of the firing-order amplitude on both shafts per gear."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        gears = np.array([r.gear for r in self.rows], dtype=float)
        ax.bar(gears - 0.2, [r.pump_order2 for r in self.rows], 0.4, label="pump shaft")
        ax.bar(gears + 0.2, [r.turbine_order2 for r in self.rows], 0.4, label="turbine shaft")
        for r in self.rows:
            ax.annotate(
                f"−{r.attenuation_db:.0f} dB",
                (r.gear + 0.2, r.turbine_order2),
                ha="center",
                va="bottom",
                fontsize=8,
            )
        ax.set_yscale("log")
        ax.set_xticks(gears)
        ax.set_xlabel("gear")
        ax.set_ylabel("firing-order torque amplitude [N·m]")
        ax.set_title("Torque converter as a filter of the engine's firing pulses")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        return fig


def ripple_by_gear(
    t: np.ndarray,
    theta: np.ndarray,
    pump_torque: np.ndarray,
    turbine_torque: np.ndarray,
    gear: np.ndarray,
    engine_speed: np.ndarray,
    *,
    cycles_per_window: int = 2,
    settle_s: float = 0.3,
) -> RippleTable:
    """Order-2 ripple on the pump and turbine shafts per gear.

    Parameters
    ----------
    t, theta, pump_torque, turbine_torque, engine_speed
        Recorded time [s], crank angle [rad], shaft torques [N·m], engine speed [rad/s].
    gear
        Engaged gear at each sample (shift phases count as the new gear).
    cycles_per_window
        Engine cycles (4π of crank angle each) per analysis window.
    settle_s
        Time after every gear change that is left out (the shift transient) [s].
    """
    t = np.asarray(t, dtype=float)
    gear = np.asarray(gear)
    change = np.concatenate([[0], np.flatnonzero(np.diff(gear.astype(float)) != 0) + 1])
    rows = []
    for g in sorted({int(v) for v in gear if float(v) > 0}):
        windows: list[tuple[float, float, float, float, float]] = []
        for start in change:
            if int(gear[start]) != g:
                continue
            end = next((c for c in change if c > start), len(t))
            first = np.searchsorted(t, t[start] + settle_s)
            span = 4 * math.pi * cycles_per_window
            k = first
            while k < end:
                stop = np.searchsorted(theta[k:end], theta[k] + span) + k
                if stop >= end:
                    break
                sl = slice(k, stop)
                a_p, pp_p = order_amplitude(t[sl], theta[sl], pump_torque[sl])
                a_t, pp_t = order_amplitude(t[sl], theta[sl], turbine_torque[sl])
                windows.append((float(np.mean(engine_speed[sl])), a_p, a_t, pp_p, pp_t))
                k = stop
        if windows:
            w = np.array(windows)
            rows.append(
                GearRipple(
                    gear=g,
                    windows=len(windows),
                    engine_rpm=float(rad_s_to_rpm(w[:, 0].mean())),
                    pump_order2=float(w[:, 1].mean()),
                    turbine_order2=float(w[:, 2].mean()),
                    pump_peak_to_peak=float(w[:, 3].mean()),
                    turbine_peak_to_peak=float(w[:, 4].mean()),
                )
            )
    return RippleTable(tuple(rows))
