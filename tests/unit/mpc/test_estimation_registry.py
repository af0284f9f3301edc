"""EKF, registry, KPIs, goldens comparison and the gear preview."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from ptctrl.controllers import ShiftSchedule
from ptctrl.errors import PtctrlError
from ptctrl.evaluation.goldens import compare
from ptctrl.evaluation.kpi import percentiles_ms
from ptctrl.evaluation.registry import CONTROLLERS, ControllerContext, make_controller
from ptctrl.mpc.control_model import build_control_model, gear_parameters
from ptctrl.mpc.estimation import ExtendedKalmanFilter, FullStateFeedback
from ptctrl.mpc.throttle_mpc import predicted_gears
from ptctrl.powertrain import default_parameters
from ptctrl.units import kmh_to_m_s


def test_ekf_recovers_unmeasured_states_from_speed_and_manifold_pressure():
    params = default_parameters()
    model = build_control_model(params, "open")
    F = model.discrete(0.1, 3)
    q = model.stage_parameters(*gear_parameters(params, 2), 0.0, 295.0)
    truth = np.array(
        [
            {
                "vehicle.v": 6.0,
                "engine.w": 160.0,
                "engine.p_m": 4.5e4,
                "engine.p_exh": 1.01e5,
                "engine.idle_integral": 0.02,
                "converter.w_s": 5.0,
                "converter.Q": 0.04,
            }[n]
            for n in model.x_names
        ]
    )
    ekf = ExtendedKalmanFilter(model, 0.1)
    u = np.array([0.15, 0.0])
    errors = []
    x = truth.copy()
    for _ in range(40):
        y = {n: x[model.x_names.index(n)] for n in ekf.outputs}
        est = ekf.estimate(y)
        errors.append(
            abs(est[model.x_names.index("converter.Q")] - x[model.x_names.index("converter.Q")])
        )
        ekf.predict(u, q)
        x = np.array(F(x, u, q)[0]).ravel()
    assert errors[-1] < 0.2 * errors[0]
    assert FullStateFeedback(model).measurements == model.x_names


def test_predicted_gears_follow_the_schedule_thresholds():
    speeds = kmh_to_m_s(np.array([10, 14, 16, 20, 31, 40, 52, 45, 44]))
    gears = predicted_gears(ShiftSchedule(), 1, speeds)
    assert list(gears) == [1, 1, 2, 2, 3, 3, 4, 4, 3]


def test_registry_knows_the_controllers_and_rejects_others():
    assert {"baseline", "throttle-mpc"} <= set(CONTROLLERS)
    from ptctrl.cycles import load_cycle

    ctx = ControllerContext(load_cycle("udds").segment(0, 10), default_parameters())
    assert make_controller("baseline", ctx).measurements
    with pytest.raises(PtctrlError, match="unknown controller"):
        make_controller("fuzzy", ctx)


def test_percentiles_and_golden_comparison():
    p = percentiles_ms(np.array([0.001, 0.002, 0.003]))
    assert p["p50"] == pytest.approx(2.0)
    assert p["max"] == pytest.approx(3.0)
    golden = {
        "kpis": {"fuel_g": 10.0, "shifts": 4},
        "tolerances": {"fuel_g": {"abs": 0.05, "rel": 0.01}, "shifts": {"abs": 0.0, "rel": 0.0}},
    }
    assert compare({"fuel_g": 10.09, "shifts": 4}, golden) == []
    assert len(compare({"fuel_g": 10.2, "shifts": 5}, golden)) == 2


def test_cli_registers_closed_loop():
    from ptctrl.cli.main import build_parser

    parser = build_parser()
    args = parser.parse_args(
        ["closed-loop", "--cycle", "udds", "--controller", "throttle-mpc", "--duration", "5"]
    )
    assert isinstance(args, argparse.Namespace)
    assert args.controller == "throttle-mpc"
    with pytest.raises(SystemExit):
        parser.parse_args(["closed-loop", "--cycle", "udds", "--controller", "nope"])
