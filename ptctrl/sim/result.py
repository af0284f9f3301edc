"""SimulationResult: named signals over time, modes, events; tables and plots."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.sim.options import Event

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["EnergyBalance", "SimulationResult"]


def _integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal integral along axis 0 (instants listed twice at events add nothing)."""
    dt = np.diff(t)
    return np.sum(0.5 * (y[1:] + y[:-1]) * dt.reshape((-1,) + (1,) * (y.ndim - 1)), axis=0)


@dataclass(frozen=True)
class EnergyBalance:
    """Where the energy of a run went, per component.

    Attributes
    ----------
    components
        Component names.
    supplied, dissipated
        Integrated supplied / dissipated energy per component [J].
    stored_change
        Change of kinetic + potential energy per component [J].
    residual
        ``(Σ supplied − Σ dissipated − Σ Δstored) / Σ supplied`` (relative; uses the
        throughput ``max(Σ supplied, Σ dissipated)`` when nothing is supplied).
    """

    components: tuple[str, ...]
    supplied: np.ndarray
    dissipated: np.ndarray
    stored_change: np.ndarray
    residual: float

    @classmethod
    def from_result(cls, res: SimulationResult) -> EnergyBalance:
        e = res.energy_by_component
        if e is None or not len(res.t):
            raise ValueError("the result carries no per-component energy")
        stored = e[:, 0, :] + e[:, 1, :]
        if res.energy_integral is not None:
            dissipated = res.energy_integral[-1, 0] - res.energy_integral[0, 0]
            supplied = res.energy_integral[-1, 1] - res.energy_integral[0, 1]
        else:
            supplied = _integral(res.t, e[:, 3, :])
            dissipated = _integral(res.t, e[:, 2, :])
        change = stored[-1] - stored[0]
        scale = max(
            float(np.sum(np.abs(supplied))),
            float(np.sum(np.abs(dissipated))),
            float(np.sum(np.abs(change))),
            1e-300,
        )
        residual = float((np.sum(supplied) - np.sum(dissipated) - np.sum(change)) / scale)
        return cls(res.energy_components, supplied, dissipated, change, residual)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{component: {"supplied_J", "dissipated_J", "stored_change_J"}}``."""
        return {
            name: {"supplied_J": float(s), "dissipated_J": float(d), "stored_change_J": float(c)}
            for name, s, d, c in zip(
                self.components, self.supplied, self.dissipated, self.stored_change, strict=True
            )
        }


@dataclass(frozen=True)
class SimulationResult:
    """Trajectories of every named signal of a plant.

    Attributes
    ----------
    t
        Sample times [s]. At an event the instant appears twice: before and after.
    names
        Signal paths (``"J1.w"``, ``"clutch.flange_a.tau"``, ...), columns of ``values``.
    values
        Array (len(t), len(names)) in SI units.
    modes
        Mode combination at each sample.
    events
        Mode switches in order.
    energy
        Array (len(t), 4): kinetic [J], potential [J], dissipated power [W], supplied
        power [W], as declared by the components.
    energy_by_component
        Array (len(t), 4, len(energy_components)): the same per component.
    energy_integral
        Array (len(t), 2, len(energy_components)): dissipated and supplied energy [J]
        since the start, integrated exactly by the integrator (quadratures).
    signal_integrals
        Integral since the start of each signal the run was asked to integrate exactly
        (:attr:`~ptctrl.sim.SolverOptions.integrated_signals`), per sample; see
        :meth:`integral`.
    """

    t: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    modes: tuple[dict[str, str], ...]
    events: tuple[Event, ...]
    energy: np.ndarray
    wall_time_s: float = 0.0
    energy_components: tuple[str, ...] = ()
    energy_by_component: np.ndarray | None = field(default=None, repr=False)
    energy_integral: np.ndarray | None = field(default=None, repr=False)
    signal_integrals: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    meta: dict[str, Any] = field(default_factory=dict)

    def integral(self, name: str) -> np.ndarray:
        """Exact integral of signal ``name`` from the start to every sample (signal unit ×
        s), where the run integrated it (``SolverOptions.integrated_signals``).

        Raises
        ------
        KeyError
            If the run did not integrate ``name``.
        """
        if name not in self.signal_integrals:
            raise KeyError(
                f"'{name}' was not integrated in this run (integrated: "
                f"{sorted(self.signal_integrals) or 'none'}); set "
                "SolverOptions(integrated_signals=...)"
            )
        return self.signal_integrals[name]

    def __getitem__(self, name: str) -> np.ndarray:
        """Trajectory of one signal by path."""
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            import difflib

            close = difflib.get_close_matches(name, self.names, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise KeyError(f"no signal '{name}'{hint}") from None

    def mode(self, path: str) -> np.ndarray:
        """Value of mode variable ``path`` at every sample (array of str)."""
        return np.array([m[path] for m in self.modes])

    def at(self, t: float) -> dict[str, float]:
        """Signals at the last sample not after ``t``."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        return dict(zip(self.names, map(float, self.values[max(i, 0)]), strict=True))

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        span = float(self.t[-1] - self.t[0]) if len(self.t) else 0.0
        return span / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def energy_balance(self) -> EnergyBalance:
        """Energy bookkeeping over the run (trapezoidal integration of the power flows)."""
        return EnergyBalance.from_result(self)

    def to_dataframe(self) -> pd.DataFrame:
        """Signals (and one column per mode variable) indexed by time."""
        import pandas as pd

        df = pd.DataFrame(self.values, columns=list(self.names))
        for key in self.modes[0] if self.modes else ():
            df[key] = self.mode(key)
        df.insert(0, "time", self.t)
        return df.set_index("time")

    def plot(self, signals: Sequence[str] | None = None, *, title: str | None = None) -> Figure:
        """One subplot per signal against time; event instants as dotted lines."""
        import matplotlib.pyplot as plt

        names = list(signals) if signals else [n for n in self.names if n.count(".") == 1][:6]
        fig, axes = plt.subplots(
            len(names), 1, sharex=True, figsize=(7, 1.8 * len(names) + 0.6), squeeze=False
        )
        for ax, name in zip(axes[:, 0], names, strict=True):
            ax.plot(self.t, self[name], lw=1.2)
            ax.set_ylabel(name, fontsize=8)
            ax.grid(True, alpha=0.3)
            for ev in self.events:
                ax.axvline(ev.t, color="0.6", lw=0.6, ls=":")
        axes[-1, 0].set_xlabel("time [s]")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        return fig
