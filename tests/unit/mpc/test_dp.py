"""Dynamic programming of the gear sequence: exactness and the quasi-static model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ptctrl.controllers.lockup import LockupCommand
from ptctrl.cycles import load_cycle
from ptctrl.errors import PtctrlError
from ptctrl.mpc.dp import (
    N_STATES,
    DpSettings,
    bellman,
    optimal_gears,
    sequence_fuel,
    transition_costs,
)
from ptctrl.mpc.quasi_static import QuasiStaticPowertrain, cached_model
from ptctrl.units import kmh_to_m_s, m_s_to_kmh, rpm_to_rad_s


@pytest.fixture(scope="module")
def model() -> QuasiStaticPowertrain:
    return QuasiStaticPowertrain()


def _brute_force(stage: np.ndarray, trans: np.ndarray, initial: int) -> tuple[float, tuple]:
    K, S = stage.shape
    best, arg = np.inf, ()
    for seq in itertools.product(range(S), repeat=K):
        cost, prev = 0.0, initial
        for k, s in enumerate(seq):
            cost += trans[k, prev, s] + stage[k, s]
            prev = s
        if cost < best:
            best, arg = cost, seq
    return best, arg


def test_bellman_equals_brute_force_enumeration():
    rng = np.random.default_rng(3)
    for trial in range(5):
        K, S = 6, 4
        stage = rng.uniform(0.0, 5.0, (K, S))
        stage[rng.uniform(size=(K, S)) < 0.2] = np.inf  # infeasible points
        stage[:, trial % S] = rng.uniform(0.0, 5.0, K)  # one state always feasible
        trans = rng.uniform(0.0, 2.0, (K, S, S))
        trans[:, np.arange(S), np.arange(S)] = 0.0
        trans[rng.uniform(size=(K, S, S)) < 0.1] = np.inf
        path, cost, _ = bellman(stage, trans, initial=trial % S)
        best, seq = _brute_force(stage, trans, trial % S)
        assert cost == pytest.approx(best, rel=1e-12)
        # the returned path achieves the returned cost
        prev, total = trial % S, 0.0
        for k, s in enumerate(path):
            total += trans[k, prev, s] + stage[k, s]
            prev = s
        assert total == pytest.approx(best, rel=1e-12)
        assert np.isfinite(stage[np.arange(K), path]).all()
        del seq


def test_bellman_reports_an_infeasible_problem():
    stage = np.array([[1.0, np.inf], [np.inf, np.inf]])
    with pytest.raises(PtctrlError, match="no feasible"):
        bellman(stage, np.zeros((2, 2)), 0)


def test_transition_rules_forbid_shifts_that_land_locked():
    costs = transition_costs(DpSettings(), np.full((1, 4), 100.0))[0]
    assert costs.shape == (N_STATES, N_STATES)
    # (gear 2, open) -> (gear 3, locked) is forbidden, -> (gear 3, open) costs a shift
    assert np.isinf(costs[2, 5])
    assert costs[2, 4] == pytest.approx(DpSettings().shift_penalty_g)
    assert costs[2, 2] == 0.0
    # no lock-up in first gear with the default rules
    assert np.isinf(costs[0, 1])


def test_dp_sequence_respects_engine_speed_limits(model):
    cycle = load_cycle("udds").segment(0.0, 200.0)
    res = optimal_gears(cycle, model=model)
    w = res.engine_speed
    assert np.all(np.isfinite(res.fuel_g))
    assert np.all(w >= model.w_idle * 0.999)
    assert np.all(w <= model.w_max)
    locked = res.lockup
    # locked only above the gear's least locked speed of the drivability constraint set
    assert np.all(w[locked] >= model.lockup_min_speed[res.gear[locked] - 1])
    # the optimum is at least as cheap as every fixed-gear alternative that is feasible
    for g in range(1, 5):
        alt = sequence_fuel(model, cycle, np.full(res.gear.size, g), np.zeros(res.gear.size, bool))
        if np.all(np.isfinite(alt)):
            shifts = 1 if g != 1 else 0
            assert res.cost <= alt.sum() + shifts * res.settings.shift_penalty_g + 1e-9
    # and cheaper in fuel than the Table 3.3 schedule without lock-up
    v = m_s_to_kmh(np.asarray(cycle.speed_at(res.time + 0.5)))
    schedule = 1 + (v > 15) + (v > 30) + (v > 50)
    assert res.fuel_total_g < sequence_fuel(model, cycle, schedule, np.zeros(v.size, bool)).sum()


def test_quasi_static_idle_and_limits(model):
    op = model.operating_points(0.0, 0.0, 1, False)
    assert float(op.engine_speed) == pytest.approx(model.w_idle, rel=1e-3)
    assert bool(op.feasible)
    # locked at a standstill: the engine would stall
    assert not bool(model.operating_points(0.0, 0.0, 1, True).feasible)
    # 130 km/h in second gear is beyond the limiter
    assert not bool(model.operating_points(kmh_to_m_s(130), 0.0, 2, False).feasible)
    # fuel rises with the acceleration demand
    f = model.operating_points(15.0, np.array([0.0, 0.5, 1.0]), 3, True).fuel_rate
    assert np.all(np.diff(f) > 0)


def test_engine_map_matches_a_direct_trim(model):
    """One map point against the full engine's own steady state (idle control on)."""
    from ptctrl.linearize import find_operating_point
    from ptctrl.plant import PlantBuilder
    from ptctrl.plant.engine import MeanValueEngine
    from ptctrl.plant.library import TorqueSource
    from ptctrl.powertrain import default_parameters

    b = PlantBuilder()
    e = b.add(MeanValueEngine("engine"))
    load = b.add(TorqueSource("load"))
    b.connect(e.flange, load.flange)
    plant = b.build()
    values = {k: v for k, v in default_parameters().items() if k in plant.parameter_names}
    w, thr = rpm_to_rad_s(2000), 0.15
    spark = 0.5
    for _ in range(4):
        op = find_operating_point(
            plant,
            values,
            fix={
                "engine.w": w,
                "engine.throttle": thr,
                "engine.spark_advance": spark,
                "engine.phi": 1.0,
                "engine.egr_area": 0.0,
            },
            free=["load.tau"],
            guess={"engine.p_m": 5e4, "engine.p_exh": 1.02e5, "engine.T_m": 293.0},
            tol=1e-6,
        )
        spark = op["engine.spark_mbt"]
    torque, fuel = op["engine.torque_brake"], op["engine.fuel_rate"]
    assert float(model.engine.fuel_rate(w, torque)) == pytest.approx(fuel, rel=5e-3)
    assert float(model.engine.throttle(w, torque)) == pytest.approx(thr, abs=5e-3)


def test_lockup_command_engages_softly_and_releases():
    cmd = LockupCommand()
    modes: dict[str, str] = {}
    y = {"engine.w": 200.0, "converter.w_t": 180.0, "engine.torque_brake": 60.0}
    first = cmd.command(0.0, True, y, modes)
    assert modes == {"converter.lockup": "slip_forward"}
    assert first < 10.0  # the clutch torque fades in
    cap = cmd.command(0.3, True, {**y, "converter.w_t": 181.0}, modes)
    # then balances the engine torque plus a limited slip deceleration
    assert 60.0 < cap <= 60.0 + cmd.inertia * (cmd.slip_rate_max + cmd.slip_rate_min) + 1e-9
    # close to locking it holds at least the engine torque plus a margin
    near = cmd.command(0.4, True, {**y, "converter.w_t": 197.0}, modes)
    assert near >= 60.0 + cmd.hold_margin
    y_locked = {**y, "converter.w_t": 200.0}
    cmd.command(0.5, True, y_locked, modes)
    assert cmd.state == "locked"
    assert cmd.command(0.9, True, y_locked, modes) == pytest.approx(cmd.capacity)
    modes.clear()
    assert cmd.command(1.0, False, y_locked, modes) == 0.0
    assert modes == {"converter.lockup": "open"}
    assert not cmd.engaged


def _engage_on_a_bench(cmd: LockupCommand, model: QuasiStaticPowertrain) -> dict[str, object]:
    """Engine side of the converter (inertia ``cmd.inertia``, constant brake torque) against
    a turbine accelerating at a constant rate; the fluid path is the steady converter
    characteristic, the clutch the commanded capacity (sampled every 0.1 s, zero-order
    hold), integrated at 1 ms until the slip crosses zero (the clutch locks)."""
    T_e, alpha, J, h, dt = 100.0, 30.0, cmd.inertia, 1e-3, 0.1  # N·m, rad/s², kg·m², s, s
    w_e, w_t0 = 190.0, 80.0  # rad/s
    modes: dict[str, str] = {}
    slip, rate = [], []
    for k in range(40):
        tk = k * dt
        y = {"engine.w": w_e, "converter.w_t": w_t0 + alpha * tk, "engine.torque_brake": T_e}
        cap = cmd.command(tk, True, y, modes)
        engaged = modes.get("converter.lockup") == "slip_forward"
        for i in range(round(dt / h)):
            w_t = w_t0 + alpha * (tk + i * h)
            tau_p = float(model.converter.torques(w_e, w_t)[0])
            dw_e = (T_e - tau_p - (cap if engaged else 0.0)) / J
            slip.append(w_e - w_t)
            rate.append(dw_e - alpha)
            if engaged and slip[-1] + rate[-1] * h <= 0.0:
                return {"t_lock": tk + i * h, "slip": np.array(slip), "rate": np.array(rate)}
            w_e += dw_e * h
    return {"t_lock": None, "slip": np.array(slip), "rate": np.array(rate)}


def test_lockup_slip_control_with_the_converter_model_locks_without_a_torque_step(model):
    cmd = LockupCommand(converter=model.converter)
    run = _engage_on_a_bench(cmd, model)
    assert run["t_lock"] is not None
    assert run["t_lock"] < 2.0  # well before the 3 s timeout
    slip, rate = run["slip"], run["rate"]
    # after the fade-in the slip closes at the planned rate (capped here): exactly at the
    # samples, where the feed-forward inverts the engine balance; in between the pump
    # torque falls with the slip while the capacity is held, so the rate drifts a little
    k = np.arange(slip.size)
    capped = (slip > 1.2 * cmd.slip_time_s * cmd.slip_rate_max) & (k >= 300)
    planned = cmd.slip_rate_max + cmd.slip_rate_min
    assert np.allclose(rate[capped & (k % 100 == 0)], -planned, rtol=1e-3)
    assert np.mean(rate[capped]) == pytest.approx(-planned, rel=0.1)
    # the slip never reverses, and it locks with the engine decelerating relative to the
    # turbine by about model_hold_margin / J: a torque step of ~10 N·m, not the engine's
    # momentum dumped into the driveline
    assert np.all(np.diff(slip[300:]) < 0)
    step = cmd.inertia * abs(rate[-1])  # N·m
    assert step < 1.5 * cmd.model_hold_margin
    # the feed-forward without the fluid path's pump torque slams the clutch shut
    crude = _engage_on_a_bench(LockupCommand(), model)
    assert crude["t_lock"] is not None
    assert cmd.inertia * abs(crude["rate"][-1]) > 10 * step


def test_the_quasi_static_model_is_built_once_per_parameter_set():
    a = cached_model({"vehicle.m": 1500.0})
    assert cached_model({"vehicle.m": 1500.0}) is a
    assert a.mass == 1500.0
    b = cached_model({"vehicle.m": 1500.0}, torque_reserve=0.1)
    assert b is not a
    assert b.torque_reserve == 0.1
