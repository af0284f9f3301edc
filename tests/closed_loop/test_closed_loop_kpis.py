"""The closed-loop KPIs of issue 15: CPU time per controller step beside the wall time,
throttle-brake overlap, infeasible time, the locked-converter engine speed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ptctrl.controllers import PedalProfile
from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.evaluation.kpi import OVERLAP_THRESHOLD, closed_loop_kpis
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.powertrain import build_powertrain, default_parameters, standstill_state
from ptctrl.sim import simulate_closed_loop


@pytest.fixture(scope="module")
def production_run():
    return run_closed_loop("production", load_cycle("udds").segment(0.0, 80.0))


def test_cpu_time_per_step_beside_the_wall_time(production_run):
    run, k = production_run.run, production_run.kpis
    assert run.step_cpu_s.shape == run.step_time_s.shape
    # one thread: the process CPU time within a call never exceeds its wall time (the
    # CPU clock's resolution as slack)
    assert np.all(run.step_cpu_s <= run.step_time_s + 1e-4)
    assert set(k.step_cpu_ms) == {"p50", "p95", "p99", "max"}
    for q in ("p50", "p99"):
        assert 0.0 <= k.step_cpu_ms[q] <= k.step_ms[q] + 0.1
    summary = json.loads(json.dumps(k.summary()))
    assert summary["step_cpu_ms"]["p99"] == pytest.approx(k.step_cpu_ms["p99"])
    assert summary["drivability_violations_total"] == 0
    assert set(summary["drivability_violations"]) >= {"lugging", "dwell", "lockup_engagement"}


def test_baseline_actuation_is_clean(production_run):
    k = production_run.kpis
    assert k.pedal_overlap_fraction == 0.0
    assert k.infeasible_time_s == 0.0
    # it locks up in 3rd from ~40 km/h: the least locked speed is above the floor
    assert k.locked_speed_margin_rpm >= 0.0
    assert k.locked_engine_speed_min_rpm >= 1200.0 + k.locked_speed_margin_rpm - 1e-6


def test_overlap_counts_samples_with_both_pedals():
    """Throttle 0.3 throughout, brake 0.1 for the first second of three: the overlap is
    the share of samples with both above the threshold (11 of 31 at 0.1 s, sample 1 s
    included), brake 0.01 (below it) is none."""
    values = default_parameters()
    plant = build_powertrain("mvem")
    x0, modes = standstill_state(plant, values)
    cycle = DriveCycle.from_arrays("flat", np.array([0.0, 3.0]), np.array([0.0, 10.0]))

    def run(brake_level: float) -> float:
        ctrl = PedalProfile(
            throttle=lambda t: 0.3, brake=lambda t: brake_level if t <= 1.0 + 1e-9 else 0.0
        )
        res = simulate_closed_loop(
            plant, ctrl, 3.0, params=values, dt=0.1,
            inputs={"vehicle.grade": 0.0, "vehicle.wind": 0.0}, x0=x0, modes=modes,
        )  # fmt: skip
        return closed_loop_kpis(
            res, cycle, controller="pedals", plant="mvem"
        ).pedal_overlap_fraction

    assert run(0.1) == pytest.approx(11 / 31)
    assert run(OVERLAP_THRESHOLD / 2) == 0.0


def test_infeasible_time_on_a_trace_beyond_the_car():
    """0 -> 100 km/h in 4 s (7 m/s², twice what the car gives): the driver floors the
    throttle and the car falls behind; the KPI says for how long (measured 7.9 s of the
    10 s run), and not at a trace the car follows."""
    cycle = DriveCycle.from_arrays(
        "too-fast", np.array([0.0, 1.0, 5.0, 10.0]), np.array([0.0, 0.0, 100.0, 100.0])
    )
    k = run_closed_loop("production", cycle).kpis
    assert 3.0 < k.infeasible_time_s < 10.0
    assert k.speed_max_error_kmh > 20.0
