"""Recording a run cheaply: states per sample now, every signal afterwards in one batch.

Evaluating all of a plant's named signals at every sample is the most expensive part of a
stepping loop; the recorder stores only the mode, ``x``, ``z``, ``u`` and the energy
integrals, and evaluates the signals and energies per mode with CasADi ``map`` when the
run is over.
"""

from __future__ import annotations

import numpy as np

from ptctrl.sim.result import SimulationResult
from ptctrl.sim.simulator import Simulator

__all__ = ["Recorder"]


class Recorder:
    """Collects samples of a :class:`~ptctrl.sim.simulator.Simulator`."""

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self.t: list[float] = []
        self.modes: list[dict[str, str]] = []
        self.x: list[np.ndarray] = []
        self.z: list[np.ndarray] = []
        self.u: list[np.ndarray] = []
        self.integrals: list[np.ndarray] = []
        self.signal_integrals: list[np.ndarray] = []

    def sample(self) -> None:
        """Store the simulator's current point."""
        sim = self.sim
        self.t.append(sim.t)
        self.modes.append(dict(sim.modes))
        self.x.append(sim.x.copy())
        self.z.append(sim.z.copy())
        self.u.append(sim.u.copy())
        self.integrals.append(sim.energy_integral.copy())
        self.signal_integrals.append(sim.signal_integral.copy())

    def result(self, wall_time_s: float) -> SimulationResult:
        """Every signal at every sample, evaluated mode by mode in batches."""
        sim = self.sim
        n = len(self.t)
        names = sim.tools().dae.signal_names
        n_comp = len(sim.tools().dae.energy_names)
        values = np.empty((n, len(names)))
        parts = np.empty((n, 4, n_comp))
        groups: dict[tuple[tuple[str, str], ...], list[int]] = {}
        for i, m in enumerate(self.modes):
            groups.setdefault(tuple(sorted(m.items())), []).append(i)
        for key, rows in groups.items():
            dae = sim.tools(dict(key)).dae
            X = (
                np.column_stack([self.x[i] for i in rows])
                if dae.x.numel()
                else np.zeros((0, len(rows)))
            )
            Z = (
                np.column_stack([self.z[i] for i in rows])
                if dae.z.numel()
                else np.zeros((0, len(rows)))
            )
            U = np.column_stack([self.u[i] for i in rows])
            P = np.tile(sim.p[:, None], (1, len(rows)))
            sig = dae.signals.map(len(rows))(X, Z, U, P).full()
            eng = dae.energy_by_component.map(len(rows))(X, Z, U, P).full()
            values[rows] = sig.T
            parts[rows] = eng.reshape(4, len(rows), n_comp).transpose(1, 0, 2)
        return SimulationResult(
            t=np.array(self.t),
            names=names,
            values=values,
            modes=tuple(self.modes),
            events=tuple(sim.events),
            energy=parts.sum(axis=2),
            wall_time_s=wall_time_s,
            energy_components=sim.tools().dae.energy_names,
            energy_by_component=parts,
            energy_integral=np.stack(self.integrals),
            signal_integrals={
                name: np.array([q[i] for q in self.signal_integrals])
                for i, name in enumerate(sim.options.integrated_signals)
            },
        )
