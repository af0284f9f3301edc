"""Closed-loop runs by name: plant, controller, cycle, road grade → trajectory and KPIs."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ptctrl.cycles import DriveCycle
from ptctrl.evaluation.kpi import MpcKpis, closed_loop_kpis
from ptctrl.evaluation.registry import ControllerContext, make_controller, plant_spec
from ptctrl.sim import ClosedLoopResult, Controller, SolverOptions, simulate_closed_loop
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["ClosedLoopRun", "grade_rad", "run_closed_loop"]


def grade_rad(percent: float) -> float:
    """Road grade in radians from percent (rise over run)."""
    return math.atan(percent / 100.0)


@dataclass(frozen=True)
class ClosedLoopRun:
    """A closed-loop run with its controller, trajectory and KPIs."""

    cycle: DriveCycle
    controller: Controller
    run: ClosedLoopResult
    kpis: MpcKpis

    def plot(self) -> Figure:
        """Speed (and the MPC's predictions), gear, pedals, engine speed, fuel rate."""
        import matplotlib.pyplot as plt

        res = self.run.result
        t = res.t
        fig, ax = plt.subplots(5, 1, sharex=True, figsize=(9, 11))
        ax[0].plot(self.cycle.time, self.cycle.speed_kmh, "k--", lw=1, label="cycle")
        ax[0].plot(t, [m_s_to_kmh(v) for v in res["vehicle.v"]], lw=1.2, label="vehicle")
        preds = [a.info["prediction"] for a in self.run.actions if "prediction" in a.info]
        for i, pr in enumerate(preds[:: max(1, len(preds) // 25)]):
            ax[0].plot(pr["t"], [m_s_to_kmh(v) for v in pr["v"]], "r-", lw=0.6, alpha=0.6,
                       label="MPC prediction" if i == 0 else None)  # fmt: skip
        ax[0].set_ylabel("speed [km/h]")
        ax[0].legend(loc="upper right")
        ax[1].step(t, res.mode("gearbox.gear"), where="post")
        ax[1].set_ylabel("gear")
        ax[2].plot(t, res["engine.throttle"], label="throttle")
        ax[2].plot(t, res["brake.command"], label="brake")
        ax[2].set_ylabel("pedal [1]")
        ax[2].legend(loc="upper right")
        ax[3].plot(t, [rad_s_to_rpm(w) for w in res["engine.w"]])
        ax[3].set_ylabel("engine [rpm]")
        ax[4].plot(t, res["engine.fuel_rate"] * 1e3)
        ax[4].set_ylabel("fuel [g/s]")
        ax[4].set_xlabel("time [s]")
        for a in ax:
            a.grid(True, alpha=0.3)
        k = self.kpis
        fig.suptitle(
            f"{k.controller} on {k.cycle}: {k.fuel_g:.1f} g fuel, speed RMS error "
            f"{k.speed_rms_error_kmh:.2f} km/h, jerk RMS {k.jerk_rms_m_s3:.2f} m/s³"
        )
        fig.tight_layout()
        return fig


def _model_parameters(engine: str, values: Mapping[str, float]) -> Mapping[str, float]:
    """What the controllers' (mean-value) models are built from: the plant's values, or
    with another engine in the plant, :func:`~ptctrl.powertrain.mean_value_parameters`."""
    from ptctrl.powertrain import mean_value_parameters

    return values if engine == "mvem" else mean_value_parameters(values)


def run_closed_loop(
    controller: str,
    cycle: DriveCycle,
    *,
    plant: str = "mvem",
    params: Mapping[str, float] | None = None,
    grade: float = 0.0,
    dt: float = 0.1,
    options: Mapping[str, Any] | None = None,
    solver_options: SolverOptions | None = None,
) -> ClosedLoopRun:
    """Drive ``cycle`` from a standstill with the controller ``controller``.

    Parameters
    ----------
    controller
        Name in :data:`ptctrl.evaluation.registry.CONTROLLERS`.
    cycle
        Reference trace.
    plant
        Name in :data:`ptctrl.evaluation.registry.PLANTS`.
    params
        Overrides of the default parameters (by path); the plant and the controller's
        models both use them (with the multi-cycle plant, the models keep the mean-value
        engine's calibration and take every other value from the plant).
    grade
        Road grade [rad], constant over the run (the car starts held on it).
    dt
        Controller period [s].
    options
        Controller options (see the factory, e.g. :func:`ptctrl.evaluation.registry.throttle_mpc`).
    solver_options
        Plant integrator settings (default :func:`~ptctrl.powertrain.solver_defaults`).
    """
    from ptctrl.powertrain import default_parameters, solver_defaults, standstill_state

    spec = plant_spec(plant)
    values = default_parameters(spec.engine, params)
    model = spec.build()
    x0, modes = standstill_state(model, values, grade=grade)
    ctx = ControllerContext(
        cycle, _model_parameters(spec.engine, values), dt, grade, plant, dict(options or {})
    )
    ctrl = make_controller(controller, ctx)
    run = simulate_closed_loop(
        model,
        ctrl,
        cycle.duration,
        params=values,
        dt=dt,
        inputs={"vehicle.grade": grade, "vehicle.wind": 0.0},
        x0=x0,
        modes=modes,
        options=solver_options or solver_defaults(spec.engine),
    )
    kpis = closed_loop_kpis(run, cycle, controller=controller, plant=plant)
    return ClosedLoopRun(cycle, ctrl, run, kpis)
