"""Closed-loop drive-cycle runs on the multi-cycle (crank-angle engine) powertrain.

Slow: on a machine with an empty JIT cache the run compiles the integrators of every
mode combination it visits (about a hundred: four cylinders' strokes times the
driveline's modes), a few seconds each.
"""

import math

import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.powertrain import build_powertrain, default_parameters, standstill_state

pytestmark = pytest.mark.integration

RPM = math.pi / 30


@pytest.mark.slow  # compiles the crank-angle idle's modes (~2 min from an empty cache)
def test_settled_idle_is_at_the_idle_target_with_the_car_held():
    plant = build_powertrain("multicycle")
    values = default_parameters("multicycle")
    x0, modes = standstill_state(plant, values)
    # the idle PI holds the mean speed; within a cycle the crank speed ripples by a few %
    assert x0["engine.w"] == pytest.approx(values["engine.w_idle"], rel=0.08)
    assert abs(x0["vehicle.v"]) < 1e-3
    assert modes["gearbox.gear"] == "1"
    assert modes["brake.state"] == "stuck"
    assert {modes[f"engine.cyl{i}"] for i in (1, 2, 3, 4)} <= {
        "induction",
        "combustion",
        "expansion",
    }


# the shift MPC engages the lock-up with a capacity just above the predicted pump torque,
# which the engine's firing pulses cross: the clutch sticks and slips at zero relative
# acceleration, the grazing case of SolverOptions.boundary_lookahead (it used to chatter)
@pytest.mark.slow
@pytest.mark.parametrize("controller", ["baseline", "throttle-mpc", "shift-mpc"])
def test_launch_segment_runs_without_fallbacks_and_tracks(controller):
    cycle = load_cycle("udds").segment(15.0, 15.0)  # idle, then the first acceleration
    run = run_closed_loop(controller, cycle, plant="multicycle", dt=0.1)
    k = run.kpis
    assert k.fallbacks == 0
    assert k.speed_rms_error_kmh < 2.0  # the mean-value plant: ~0.4 km/h
    res = run.run.result
    assert np.all(res["engine.w"] < 6500 * RPM)  # never near the fuel cut-off
    assert res["vehicle.v"][-1] > 4.0  # the car launched


@pytest.mark.slow
def test_cli_simulates_a_drive_cycle_segment_with_the_multicycle_engine(capsys, tmp_path):
    import json

    from ptctrl.cli.main import main

    argv = ["simulate", "--engine", "multicycle", "--cycle", "udds"]
    argv += ["--start", "15", "--duration", "8", "--json", "--out", str(tmp_path)]
    assert main(argv) == 0
    kpis = json.loads(capsys.readouterr().out)
    assert kpis["speed_rms_error_kmh"] < 2.0
    assert abs(kpis["energy_balance_residual"]) < 0.01
    assert (tmp_path / "cycle.png").stat().st_size > 0
