"""The road-grade and mass EKF behind the default sensors, against the plant's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import ClosedLoopRun, run_closed_loop
from ptctrl.mpc.road_estimation import ROAD_STATES, RoadEkfTuning, RoadGradeMassEkf
from ptctrl.powertrain import default_parameters
from ptctrl.sensors import SensorSet
from ptctrl.sim.inputs import SignalLike


def _run(grade: SignalLike, mass_factor: float, duration: float) -> ClosedLoopRun:
    values = default_parameters()
    return run_closed_loop(
        "shift-mpc",
        load_cycle("udds"),
        start=0.0,
        duration=duration,
        sensors=SensorSet.from_parameters(values),
        road_grade=grade,
        plant_overrides={"vehicle.m": mass_factor * float(values["vehicle.m"])},
    )


def _estimates(run: ClosedLoopRun, key: str) -> np.ndarray:
    return np.array([a.info["estimate"][key] for a in run.run.actions])


def _errors_after_launch(grade: float, mass: float) -> tuple[float, float]:
    """Grade RMS error [1] and largest mass error [1] from 30 s to 60 s of UDDS (20 s at
    rest, one launch to 30 km/h with two shifts, a coast) on a constant ``grade``."""
    run = _run(math.atan(grade), mass, 60.0)
    t = run.run.result.t[: len(run.run.actions)]
    late = t >= 30.0
    g = np.tan(_estimates(run, "grade"))[late]
    m = _estimates(run, "mass_factor")[late]
    return float(np.sqrt(np.mean((g - grade) ** 2))), float(np.max(np.abs(m / mass - 1.0)))


def test_the_ekf_learns_the_payload_from_the_first_launch() -> None:
    # the start: level road, +20 % mass unknown to the controller; its limits
    # (0.5 % grade RMS, 5 % mass) hold from 30 s on, i.e. after one launch
    grade_rms, mass_max = _errors_after_launch(0.0, 1.2)
    assert grade_rms < 5e-3
    assert mass_max < 0.05


@pytest.mark.xfail(
    strict=True,
    reason="a trip that starts uphill: grade and mass are told apart only by the "
    "launch's varying acceleration, and the model's force error splits between them "
    "(measured: grade RMS ~0.6 %, the mass ~5 % low)",
)
def test_the_ekf_learns_grade_and_payload_from_a_launch_uphill() -> None:
    grade_rms, mass_max = _errors_after_launch(0.03, 1.1)
    assert grade_rms < 5e-3
    assert mass_max < 0.05


def test_the_grade_is_learnt_while_braking_and_the_mass_does_not_take_it_up() -> None:
    # UDDS brakes from 50 km/h to a stop from 115 s to 125 s; the road ramps 0 -> 3 %
    # from 116 s to 122 s meanwhile. The grade is learnt under the brake (the brake
    # gain's uncertainty weighs the force balance down, it does not stop it), so it is
    # known at the stop and the next launch does not push it into the mass.
    def grade(t: float) -> float:
        return math.atan(0.03 * min(max((t - 116.0) / 6.0, 0.0), 1.0))

    run = _run(grade, 1.2, 130.0)
    t = run.run.result.t[: len(run.run.actions)]
    g = np.tan(_estimates(run, "grade"))
    m = _estimates(run, "mass_factor")
    at = int(np.searchsorted(t, 123.0))
    assert g[at] == pytest.approx(0.03, abs=0.01), g[at - 80 : at + 1]
    assert abs(m[-1] - m[int(np.searchsorted(t, 114.0))]) < 0.02


def test_road_states_and_defaults() -> None:
    ekf = RoadGradeMassEkf(default_parameters(), 0.1, SensorSet.from_parameters({}).measurement_std)
    assert ekf.grade == 0.0  # before the first update
    assert ekf.mass_factor == 1.0
    tn = RoadEkfTuning()
    # the mass is a constant over a trip: its walk over an hour is small against the
    # payloads it tells apart (its prior)
    assert tn.mass_walk * math.sqrt(3600.0) < 0.1 * tn.mass_initial
    assert ROAD_STATES == ("road.grade", "vehicle.mass_factor")
