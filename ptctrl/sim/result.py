"""SimulationResult: named signals over time, modes, events; tables and plots."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.sim.simulator import Event

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["SimulationResult"]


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
    """

    t: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    modes: tuple[dict[str, str], ...]
    events: tuple[Event, ...]
    energy: np.ndarray
    wall_time_s: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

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
