"""Closed-loop runs by name: plant, controller, cycle, road grade → trajectory and KPIs."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.controllers.drivability import DrivabilityConstraints, split_calibration
from ptctrl.cycles import DriveCycle
from ptctrl.errors import ParameterError, SimulationError
from ptctrl.evaluation.estimation import (
    EstimationErrors,
    estimation_errors,
    logged_estimates,
)
from ptctrl.evaluation.kpi import MpcKpis, closed_loop_kpis
from ptctrl.evaluation.registry import ControllerContext, make_controller, plant_spec
from ptctrl.plant import Plant
from ptctrl.sim import ClosedLoopResult, Controller, SolverOptions, simulate_closed_loop
from ptctrl.sim.closed_loop import Sensing
from ptctrl.sim.inputs import SignalLike
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "THESIS_BASELINES",
    "ClosedLoopRun",
    "grade_rad",
    "run_closed_loop",
    "start_gear",
    "trimmed_start",
]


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
    #: The plant's vehicle mass over the controllers' model's [1] (1: the controllers
    #: know the car's mass; 1.2: a 20 % payload they were not told about).
    mass_factor: float = 1.0

    @property
    def feedback(self) -> str:
        """What the controller read: ``"truth"`` or ``"sensors"``."""
        return self.run.feedback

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

    def estimation_errors(self, settle_s: float | None = None) -> EstimationErrors:
        """The road-grade/mass estimator's errors against the plant's truth from
        ``settle_s`` [s] on (:func:`~ptctrl.evaluation.estimation.estimation_errors`;
        ``None``: from 30 s, or from the start in a shorter run).

        Raises
        ------
        PtctrlError
            The run was not on sensors, or ``settle_s`` leaves no sample.
        """
        return estimation_errors(self.run, self.mass_factor, settle_s)

    def plot_estimates(self, mass_factor: float | None = None) -> Figure:
        """Estimate vs truth of a run on sensors, with ±2σ error bands: road grade [%]
        (truth: the plant's ``vehicle.grade``), mass over the controller's [1] (truth:
        ``mass_factor``, default the run's :attr:`mass_factor`) and the vehicle speed's
        estimation error [km/h].

        Raises
        ------
        PtctrlError
            The run was not on sensors (no estimates logged).
        """
        import matplotlib.pyplot as plt

        est = logged_estimates(self.run)
        t = self.run.t
        res = self.run.result
        mass_factor = self.mass_factor if mass_factor is None else mass_factor
        g, sg = est["grade"], est["grade_std"]
        m, sm = est["mass_factor"], est["mass_factor_std"]
        v, sv = est["vehicle.v"], est["vehicle.v_std"]
        fig, ax = plt.subplots(3, 1, sharex=True, figsize=(9, 8))
        pct = 100 * np.tan(g)
        ax[0].fill_between(t, 100 * np.tan(g - 2 * sg), 100 * np.tan(g + 2 * sg), alpha=0.3,
                           label="±2σ")  # fmt: skip
        ax[0].plot(t, pct, lw=1.2, label="estimate")
        ax[0].plot(t, 100 * np.tan(res["vehicle.grade"]), "k--", lw=1, label="truth")
        ax[0].set_ylabel("grade [%]")
        ax[1].fill_between(t, m - 2 * sm, m + 2 * sm, alpha=0.3, label="±2σ")
        ax[1].plot(t, m, lw=1.2, label="estimate")
        ax[1].axhline(mass_factor, color="k", ls="--", lw=1, label="truth")
        ax[1].set_ylabel("mass / model's [1]")
        err = [m_s_to_kmh(x) for x in v - res["vehicle.v"]]
        band = [m_s_to_kmh(2 * x) for x in sv]
        ax[2].fill_between(t, [-b for b in band], band, alpha=0.3, label="±2σ")
        ax[2].plot(t, err, lw=1, label="estimate − truth")
        ax[2].set_ylabel("speed error [km/h]")
        ax[2].set_xlabel("time [s]")
        for a in ax:
            a.grid(True, alpha=0.3)
            a.legend(loc="upper right")
        fig.suptitle(f"{self.kpis.controller} on {self.kpis.cycle}: estimates on sensors")
        fig.tight_layout()
        return fig


def _model_parameters(engine: str, values: Mapping[str, float]) -> Mapping[str, float]:
    """What the controllers' (mean-value) models are built from: the plant's values, or
    with another engine in the plant, :func:`~ptctrl.powertrain.mean_value_parameters`."""
    from ptctrl.powertrain import mean_value_parameters

    return values if engine == "mvem" else mean_value_parameters(values)


#: Controllers whose start gear is the thesis schedule's (the others: the production map's).
THESIS_BASELINES = ("thesis", "baseline")


def start_gear(controller: str, speed: float, params: Mapping[str, float]) -> int:
    """The gear a mid-cycle start at ``speed`` [m/s] begins in: the thesis schedule's
    (Table 3.3) for the thesis baseline, the production map's at a light pedal for every
    other controller (the baseline savings are quoted against), moved into the constraint
    set's engine-speed limits (down while the turbine speed is below the least after an
    upshift, up while it is above the largest after a downshift)."""
    from ptctrl.controllers.production import ProductionCalibration
    from ptctrl.controllers.shift_guard import ShiftGuard
    from ptctrl.controllers.shift_schedule import ShiftSchedule

    if controller in THESIS_BASELINES:
        gear = ShiftSchedule().gear_at(speed)
    else:
        gear = ProductionCalibration.from_parameters(params).gear_at(speed)
    guard = ShiftGuard.from_parameters(params)
    c = guard.constraints
    while gear > 1 and guard.turbine_speed(speed, gear) < c.w_upshift_min:
        gear -= 1
    while gear < guard.n_gears and guard.turbine_speed(speed, gear) > c.w_downshift_max:
        gear += 1
    return gear


def trimmed_start(
    plant: Plant,
    values: Mapping[str, float],
    *,
    speed: float,
    acceleration: float,
    gear: int,
    grade: float = 0.0,
    constraints: DrivabilityConstraints | None = None,
) -> tuple[int, tuple[dict[str, float], dict[str, str], dict[str, float]]]:
    """The gear and the trimmed state (:func:`~ptctrl.powertrain.moving_start.moving_state`)
    of a start in motion, saturated to what the car can do.

    ``gear`` first; where it has no trim (the trace asks more than it gives, e.g. +8 % at
    120 km/h in 4th, or the converter sits at its coupling point near idle), the lower
    gears, then the higher ones, within the constraint set's engine-speed limits; where
    no gear has one, the same at half the acceleration, then at none: the best feasible
    start, as the planners saturate to the best feasible action.

    Returns
    -------
    gear, (x0, modes, inputs)

    Raises
    ------
    SimulationError
        No gear and no acceleration gives a trim (the first failure's message).
    """
    from ptctrl.controllers.shift_guard import ShiftGuard
    from ptctrl.powertrain.moving_start import moving_state

    guard = ShiftGuard.from_parameters(values, constraints)
    c = guard.constraints
    order = [*range(gear, 0, -1), *range(gear + 1, guard.n_gears + 1)]
    gears = [
        g
        for g in order
        if g == gear or c.w_upshift_min <= guard.turbine_speed(speed, g) <= c.w_downshift_max
    ]
    first: SimulationError | None = None
    for a in dict.fromkeys((acceleration, 0.5 * acceleration, 0.0)):
        for g in gears:
            try:
                return g, moving_state(
                    plant, values, speed=speed, acceleration=a, gear=g, grade=grade
                )
            except SimulationError as exc:
                first = first or exc
    assert first is not None
    raise first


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
    start: float | None = None,
    duration: float | None = None,
    sensors: Sensing | None = None,
    road_grade: SignalLike | None = None,
    plant_overrides: Mapping[str, float] | None = None,
    mass_factor: float = 1.0,
    estimator_tuning: Any = None,
) -> ClosedLoopRun:
    """Drive ``cycle`` (from ``start``) with the controller ``controller``.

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
    start
        Start of the run in ``cycle`` [s] (``None``: from its beginning, at a standstill).
        Where the trace moves at ``start``, the car starts in the trimmed steady state at
        the trace's speed and acceleration there
        (:func:`~ptctrl.powertrain.moving_start.moving_state`, converter open) in the gear
        of :func:`start_gear`, and the controller starts in that gear
        (:attr:`~ptctrl.evaluation.registry.ControllerContext.initial_gear`); where it is at
        rest, at a standstill. The run and its KPIs cover ``cycle.segment(start,
        duration)``, re-timed to start at 0.
    duration
        Length of the run from ``start`` [s] (default: to the end of ``cycle``).
    sensors
        A sensor layer (:class:`ptctrl.sensors.SensorSet`, any
        :class:`~ptctrl.sim.closed_loop.Sensing`): the controller runs on its readings
        behind the estimator :class:`~ptctrl.mpc.sensor_feedback.SensorFeedback` (a
        :class:`~ptctrl.mpc.road_estimation.RoadGradeMassEkf` with the sensors' noise and
        ``estimator_tuning``, a :class:`~ptctrl.mpc.road_estimation.RoadEkfTuning`), which
        announces the estimated grade to it. ``None`` (default): on the plant's signals.
    road_grade
        The plant's road grade [rad] (constant, a function of time or a table) when it
        differs from the announced ``grade``: unannounced to the controller, which still
        previews ``grade``. The car starts held on ``grade``.
    plant_overrides
        Parameter values (by path) the plant takes but the controllers' models do not
        (e.g. ``{"converter.K": ...}``: a plant that differs from the controllers' model).
    mass_factor
        The plant's vehicle mass over the controllers' model's [1], applied after
        ``plant_overrides`` (1.2: a 20 % payload the controllers are not told about).

    Raises
    ------
    SimulationError
        A start in motion on the multi-cycle plant (trimmed on the mean-value engine only).
    """
    from ptctrl.powertrain import default_parameters, solver_defaults, standstill_state
    from ptctrl.powertrain.moving_start import AT_REST

    spec = plant_spec(plant)
    speed = 0.0 if start is None else float(cycle.speed_at(float(start)))
    moving = start is not None and speed > AT_REST
    if moving and spec.engine != "mvem":
        # before the plant is built (the crank-angle plant takes a while)
        raise SimulationError(
            f"--start {start:g} s: the trace moves there ({m_s_to_kmh(speed):.1f}"
            f" km/h) and a start in motion is trimmed on the mean-value plant only; plant "
            f"'{plant}' starts at a standstill (give --plant mvem or a start at rest)"
        )
    # the plant takes its parameters; the controllers also the calibration tables
    # (drivability.*, production_*.*), which no plant declares
    plant_params, calibration = split_calibration(params)
    values = default_parameters(spec.engine, plant_params)
    model = spec.build()
    model_values = {**_model_parameters(spec.engine, values), **calibration}
    if plant_overrides:
        values = values.with_overrides(dict(plant_overrides))
    if not (math.isfinite(mass_factor) and mass_factor > 0.0):
        raise ParameterError(f"mass_factor {mass_factor:g}: must be a positive number")
    if mass_factor != 1.0:
        values = values.with_overrides({"vehicle.m": mass_factor * float(values["vehicle.m"])})
    gear, pedal, opts = 1, None, dict(options or {})
    if start is None:
        x0, modes = standstill_state(model, values, grade=grade)
    else:
        start = float(start)
        length = cycle.duration - start if duration is None else float(duration)
        # the trace's acceleration just after the start (what the first samples follow)
        accel = float(cycle.acceleration_at(start + 0.5, window=1.0))
        cycle = cycle.segment(start, length)
        if moving:
            gear, (x0, modes, trimmed) = trimmed_start(
                model,
                values,
                speed=speed,
                acceleration=accel,
                gear=start_gear(controller, speed, model_values),
                grade=grade,
                constraints=DrivabilityConstraints.from_parameters(calibration),
            )
            # the trimmed pedal, for a bumpless start of the controllers that read it
            pedal = float(trimmed["engine.throttle"] - trimmed["brake.command"])
        else:
            x0, modes = standstill_state(model, values, grade=grade)
    ctx = ControllerContext(
        cycle, model_values, dt, grade, plant, opts, initial_gear=gear, initial_pedal=pedal
    )
    ctrl = make_controller(controller, ctx)
    if sensors is not None:
        from ptctrl.mpc.road_estimation import RoadGradeMassEkf
        from ptctrl.mpc.sensor_feedback import SensorFeedback

        std = getattr(sensors, "measurement_std", None)
        ekf = RoadGradeMassEkf(model_values, dt, std, estimator_tuning)
        ctrl = SensorFeedback(ctrl, ekf, sensors.provides, initial_gear=gear)
    run = simulate_closed_loop(
        model,
        ctrl,
        cycle.duration,
        params=values,
        dt=dt,
        inputs={"vehicle.grade": grade if road_grade is None else road_grade, "vehicle.wind": 0.0},
        x0=x0,
        modes=modes,
        options=solver_options or solver_defaults(spec.engine),
        sensors=sensors,
    )
    kpis = closed_loop_kpis(
        run, cycle, controller=controller, plant=plant, constraints=ctx.constraints
    )
    mass_factor = float(values["vehicle.m"]) / float(model_values["vehicle.m"])
    return ClosedLoopRun(cycle, ctrl, run, kpis, mass_factor)
