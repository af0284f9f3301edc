"""Control-oriented models derived from the plant components."""

from __future__ import annotations

import numpy as np
import pytest

from ptctrl.mpc.control_model import build_control_model, gear_parameters
from ptctrl.powertrain import default_parameters


@pytest.fixture(scope="module")
def params():
    return default_parameters()


@pytest.fixture(scope="module")
def model(params):
    return build_control_model(params, "open")


def _cruise(model):
    # 33 km/h in third gear, engine above the turbine, converter flowing forward
    values = {
        "vehicle.v": 9.2,
        "engine.w": 150.0,
        "engine.p_m": 4.0e4,
        "engine.p_exh": 1.0e5,
        "engine.idle_integral": 0.03,
        "converter.w_s": 50.0,
        "converter.Q": 0.03,
    }
    return np.array([values[n] for n in model.x_names])


def test_states_are_the_documented_reduction(model, params):
    assert set(model.x_names) == {
        "vehicle.v",
        "engine.w",
        "engine.p_m",
        "engine.p_exh",
        "engine.idle_integral",
        "converter.w_s",
        "converter.Q",
    }
    assert set(model.stiff) == {"converter.Q", "converter.w_s", "engine.p_exh", "engine.p_m"}
    locked = build_control_model(params, "locked")
    assert set(locked.x_names) == {
        "vehicle.v",
        "engine.p_m",
        "engine.p_exh",
        "engine.idle_integral",
    }


def test_full_state_feedback_reads_plant_signals(model):
    y = {n: float(i) for i, n in enumerate(model.x_names)}
    assert np.allclose(model.state_from_measurements(y), np.arange(model.nx))


def test_model_takes_the_plant_parameters(params, model):
    heavy = build_control_model({**dict(params), "vehicle.m": 2000.0}, "open")
    x = _cruise(model)
    q = model.stage_parameters(*gear_parameters(params, 3), 0.0, 295.0)
    u = np.array([0.2, 0.0])
    a, b = float(model.f(x, u, q)[0]), float(heavy.f(x, u, q)[0])
    assert a > 0
    assert 0 < b < a  # same traction, more mass (and more rolling resistance)


def test_grade_and_brake_decelerate(params, model):
    x = _cruise(model)
    q0 = model.stage_parameters(*gear_parameters(params, 3), 0.0, 295.0)
    q5 = model.stage_parameters(*gear_parameters(params, 3), np.arctan(0.05), 295.0)
    u = np.array([0.1, 0.0])
    a0, a5 = float(model.f(x, u, q0)[0]), float(model.f(x, u, q5)[0])
    assert a5 == pytest.approx(a0 - 9.81 * np.sin(np.arctan(0.05)), abs=0.02)
    braking = float(model.f(x, np.array([0.0, 0.5]), q0)[0])
    assert braking < -2.0


@pytest.mark.parametrize("throttle", [0.0, 0.2, 0.5, 1.0])
def test_discrete_step_is_robust_to_throttle_steps(params, model, throttle):
    F = model.discrete(0.1, 3)
    q = model.stage_parameters(*gear_parameters(params, 2), 0.0, 295.0)
    x = _cruise(model)
    x[model.x_names.index("engine.p_m")] = 1.5e4  # closed throttle before the step
    for _ in range(20):
        x_next, fuel, _ = F(x, np.array([throttle, 0.0]), q)
        x = np.array(x_next).ravel()
        assert np.all(np.isfinite(x))
        assert float(fuel) >= 0.0
    p_m = x[model.x_names.index("engine.p_m")]
    assert 5e3 < p_m < 1.05e5
