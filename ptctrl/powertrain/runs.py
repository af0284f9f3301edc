"""Drive-cycle runs of the powertrain: initial state, closed loop, KPIs, plots."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ptctrl.controllers import BaselineController
from ptctrl.cycles import DriveCycle
from ptctrl.plant import Plant
from ptctrl.powertrain.builder import build_powertrain, default_parameters, solver_defaults
from ptctrl.powertrain.energy import energy_breakdown
from ptctrl.powertrain.kpi import CycleKpis, cycle_kpis
from ptctrl.powertrain.standstill import standstill_state
from ptctrl.sim import ClosedLoopResult, Controller, SolverOptions, simulate_closed_loop
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["CycleRun", "baseline_controller", "run_cycle", "standstill_state"]

#: Inputs held at these values when nobody sets them.
ROAD = {"vehicle.grade": 0.0, "vehicle.wind": 0.0}


def baseline_controller(cycle: DriveCycle, params: Mapping[str, float]) -> BaselineController:
    """Driver + Table 3.3 schedule behind the shift guard, for the car of ``params``
    (:meth:`~ptctrl.controllers.baseline.BaselineController.from_parameters`: the driver's
    feed-forward from the plant's :class:`~ptctrl.plant.driveline.RoadLoad`, the guard from
    its gear ratios and the ``drivability.`` overrides)."""
    return BaselineController.from_parameters(cycle, params)


@dataclass(frozen=True)
class CycleRun:
    """A drive-cycle run: the closed-loop trajectory, its cycle and KPIs."""

    cycle: DriveCycle
    run: ClosedLoopResult
    kpis: CycleKpis

    def energy(self) -> dict[str, float]:
        """Energy flows of the run by category [J] (see :func:`energy_breakdown`)."""
        return energy_breakdown(self.run.result)

    def plot(self) -> Figure:
        """Speed vs reference, gear, pedals, engine speed, fuel rate (no recomputation)."""
        import matplotlib.pyplot as plt

        res = self.run.result
        t = res.t
        fig, ax = plt.subplots(5, 1, sharex=True, figsize=(9, 10))
        ax[0].plot(self.cycle.time, self.cycle.speed_kmh, "k--", lw=1, label="cycle")
        ax[0].plot(t, m_s_to_kmh(res["vehicle.v"]), lw=1.2, label="vehicle")
        ax[0].set_ylabel("speed [km/h]")
        ax[0].legend(loc="upper right")
        ax[1].step(t, res.mode("gearbox.gear"), where="post")
        ax[1].set_ylabel("gear")
        ax[2].plot(t, res["engine.throttle"], label="throttle")
        ax[2].plot(t, res["brake.command"], label="brake")
        ax[2].set_ylabel("pedal [1]")
        ax[2].legend(loc="upper right")
        ax[3].plot(t, rad_s_to_rpm(res["engine.w"]))
        ax[3].set_ylabel("engine [rpm]")
        ax[4].plot(t, res["engine.fuel_rate"] * 1e3)
        ax[4].set_ylabel("fuel [g/s]")
        ax[4].set_xlabel("time [s]")
        for a in ax:
            a.grid(True, alpha=0.3)
        fig.suptitle(
            f"{self.cycle.name}: {self.kpis.fuel_l_per_100km:.2f} L/100 km, "
            f"speed RMS error {self.kpis.speed_rms_error_kmh:.2f} km/h"
        )
        fig.tight_layout()
        return fig


def run_cycle(
    cycle: DriveCycle,
    *,
    params: Mapping[str, float] | None = None,
    engine: str = "mvem",
    controller: Controller | None = None,
    plant: Plant | None = None,
    dt: float = 0.05,
    options: SolverOptions | None = None,
    progress: Callable[[float], object] | None = None,
) -> CycleRun:
    """Drive ``cycle`` from a standstill with the baseline (or a given) controller.

    Parameters
    ----------
    cycle
        Reference trace.
    params
        Overrides of the default sedan parameters (by path).
    engine
        Engine variant of :func:`build_powertrain`.
    controller
        Any :class:`~ptctrl.sim.Controller`; default the rule-based baseline.
    plant
        A pre-built plant (reuse its compiled functions across runs).
    dt
        Controller sample period [s].
    options
        Integrator settings (default :func:`~ptctrl.powertrain.solver_defaults`).
    progress
        Called with the simulated time [s] about once per simulated second.
    """
    values = default_parameters(engine, params)
    plant = plant or build_powertrain(engine)
    x0, modes = standstill_state(plant, values)
    controller = controller or baseline_controller(cycle, values)
    run = simulate_closed_loop(
        plant,
        controller,
        cycle.duration,
        params=values,
        dt=dt,
        inputs=ROAD,
        x0=x0,
        modes=modes,
        options=options or solver_defaults(engine),
    )
    return CycleRun(cycle, run, cycle_kpis(run, cycle))
