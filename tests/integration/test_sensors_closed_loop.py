"""Closed loop on sensors: the option, the refusal of an unwrapped controller, and the
road-grade and mass EKF behind the throttle MPC (issue 17)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.errors import PtctrlError, SimulationError
from ptctrl.evaluation.runner import grade_rad, run_closed_loop
from ptctrl.powertrain import build_powertrain, default_parameters, standstill_state
from ptctrl.sensors import SensorSet
from ptctrl.sim.closed_loop import Action, simulate_closed_loop


@pytest.fixture(scope="module")
def values():
    return default_parameters()


def test_production_on_sensors_tracks_like_on_truth(values) -> None:
    cycle = load_cycle("udds")
    truth = run_closed_loop("production", cycle, start=200, duration=30)
    sensed = run_closed_loop(
        "production", cycle, start=200, duration=30, sensors=SensorSet.from_parameters(values)
    )
    assert truth.feedback == "truth"
    assert sensed.feedback == "sensors"
    # the KPIs say which (and so their JSON, the CLI's and kpis.json)
    assert truth.kpis.feedback == "truth"
    assert sensed.kpis.summary()["feedback"] == "sensors"
    # measured: 0.119 vs 0.130 km/h, fuel within 0.01 %
    assert sensed.kpis.speed_rms_error_kmh == pytest.approx(
        truth.kpis.speed_rms_error_kmh, abs=0.05
    )
    assert sensed.kpis.fuel_g == pytest.approx(truth.kpis.fuel_g, rel=0.01)
    t = sensed.run.t
    grade = np.array([100 * math.tan(a.info["estimate"]["grade"]) for a in sensed.run.actions])
    # on the flat at the controller's mass, once the first seconds' start-up transient
    # (from the ±3 % prior) is over: the 0.5 % RMS (measured 0.38 %), and no
    # excursion beyond 1.2 % (measured 0.95 % at 25 s, a tip-in where the control
    # model's force error, learnt sample by sample, shows as grade)
    late = grade[t >= 5.0]
    assert float(np.sqrt(np.mean(late**2))) <= 0.5
    assert np.max(np.abs(late)) < 1.2
    # estimate vs truth with error bands; a run on truth has none to plot
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    fig = sensed.plot_estimates(mass_factor=1.0)
    band = fig.axes[0].collections[0].get_paths()[0].vertices[:, 1]
    assert len(fig.axes) == 3
    assert np.ptp(band) > 0.0  # a band, not a line
    with pytest.raises(PtctrlError, match="run on truth: no estimates to plot"):
        truth.plot_estimates()


class _ReadsExhaust:
    measurements = ("engine.p_exh",)

    def reset(self, t0: float) -> None:
        pass

    def step(self, t: float, y) -> Action:
        return Action()


def test_a_controller_reading_what_no_sensor_gives_is_refused(values) -> None:
    plant = build_powertrain("mvem")
    x0, modes = standstill_state(plant, values)
    with pytest.raises(SimulationError, match=r"\['engine.p_exh'\], which no sensor provides"):
        simulate_closed_loop(
            plant,
            _ReadsExhaust(),
            1.0,
            params=values,
            dt=0.1,
            x0=x0,
            modes=modes,
            sensors=SensorSet.from_parameters(values),
        )


def test_sensor_base_period_must_divide_dt(values) -> None:
    plant = build_powertrain("mvem")
    sensors = SensorSet.from_parameters({"sensors.crank_trace_period": 0.03})
    message = r"sensor base period 0\.01 s must divide dt = 0\.015"
    with pytest.raises(SimulationError, match=message):
        simulate_closed_loop(plant, _ReadsExhaust(), 1.0, params=values, dt=0.015, sensors=sensors)


def test_ekf_learns_an_unannounced_grade_and_payload(values) -> None:
    """3 % grade and +20 % mass unknown to the throttle MPC, UDDS 300-360 s (a stop and a
    launch: the launch's acceleration is what separates the mass from the grade)."""
    run = run_closed_loop(
        "throttle-mpc",
        load_cycle("udds"),
        start=300,
        duration=60,
        sensors=SensorSet.from_parameters(values),
        road_grade=grade_rad(3.0),
        mass_factor=1.2,
    )
    t = run.run.t
    est = [a.info["estimate"] for a in run.run.actions]
    grade = np.array([100 * math.tan(e["grade"]) for e in est])
    mass = np.array([e["mass_factor"] for e in est])
    # while cruising (t 5-35 s), before any launch, only the road force is observable
    # (at a steady speed m·(g·sinθ + …) is one equation for two unknowns) and the
    # grade takes up all of the force balance's error: the unknown payload's share
    # (the force is that of a 3.84 % grade at the model's mass) less the control model's
    # part-load torque error. Measured RMS 0.60 %, worst 1.92 % (2.6 % on average);
    # bounds 1 % / 2.5 %. The launch at ~50 s then tells mass from grade (measured at
    # 60 s: 3.28 %, mass 1.219): within 1 % and 5 % of the truth.
    cruise = (t > 5) & (t < 35)
    error = grade[cruise] - 3.0
    rms, worst = float(np.sqrt(np.mean(error**2))), float(np.max(np.abs(error)))
    assert rms < 1.0, (rms, worst)
    assert worst < 2.5, (rms, worst)
    assert abs(grade[-1] - 3.0) < 1.0
    assert mass[-1] == pytest.approx(1.2, rel=0.05)
    # the mass is held where it cannot be told from the grade (measured 1.00-1.03)
    assert np.all(np.abs(mass[cruise] - 1.0) < 0.05)
    assert run.kpis.speed_rms_error_kmh < 0.6  # measured 0.49 (0.31 with the EKF before 243bc45)
