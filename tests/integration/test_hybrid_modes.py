"""Clutches and dynamometers in simulation: events, momentum, closed-loop speed holding."""

import numpy as np
import pytest

from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import (
    PID,
    Fixed,
    FrictionClutch,
    Inertia,
    OneWayClutch,
    PMDCMotor,
    SpeedSensor,
    SpringDamper,
    TorqueSource,
)
from ptctrl.sim import SolverOptions, simulate

TIGHT = SolverOptions(rtol=1e-11, atol=1e-12)


def _clutch_rig():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, clutch, j2 = b.add(Inertia("J1")), b.add(FrictionClutch("clutch")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, clutch.flange_a)
    b.connect(clutch.flange_b, j2.flange_a)
    return b.build()


def test_friction_clutch_locks_when_slip_crosses_zero_and_conserves_momentum():
    plant = _clutch_rig()
    J1, J2, T, w10 = 0.4, 1.2, 5.0, 100.0
    params = {
        "J1.J": J1,
        "J2.J": J2,
        "clutch.mu": 0.3,
        "clutch.r_inner": 0.1,
        "clutch.r_outer": 0.15,
        "clutch.n_faces": 2.0,
    }
    f_normal = 400.0
    cap = 0.3 * (2.0 / 2.0) * (0.1 + 0.15) * f_normal  # 30 N·m
    res = simulate(
        plant,
        params,
        {"T.tau": T, "clutch.f_normal": f_normal},
        5.0,
        x0={"J1.w": w10},
        dt=0.01,
        options=TIGHT,
    )
    locks = [e for e in res.events if e.after == "stuck"]
    assert len(locks) == 1
    t_lock = w10 / (cap / J2 + (cap - T) / J1)
    assert locks[0].t == pytest.approx(t_lock, abs=1e-6)
    after = res.t > locks[0].t
    np.testing.assert_allclose(res["J1.w"][after], res["J2.w"][after], rtol=0, atol=1e-9)
    # stays locked: transmitted torque J2/(J1+J2)·T is below capacity
    assert set(res.mode("clutch.state")[after]) == {"stuck"}
    # angular momentum J1 w1 + J2 w2 = J1 w10 + T t throughout, across the event too
    momentum = J1 * res["J1.w"] + J2 * res["J2.w"]
    np.testing.assert_allclose(momentum, J1 * w10 + T * res.t, rtol=1e-9)


def test_friction_clutch_breaks_away_above_capacity():
    plant = _clutch_rig()
    params = {"J1.J": 0.4, "J2.J": 1.2}
    # stuck initially; T/(J1+J2)·J2 = 0.75 T transmitted > capacity 7.5 N·m for T = 20 N·m
    res = simulate(
        plant,
        params,
        {"T.tau": 20.0, "clutch.f_normal": 100.0},
        0.5,
        modes={"clutch.state": "stuck"},
        dt=0.01,
        options=TIGHT,
    )
    assert res.mode("clutch.state")[-1] == "slip_forward"
    assert res["J1.w"][-1] > res["J2.w"][-1]


def test_one_way_clutch_holds_reverse_torque_and_frees_on_forward_torque():
    b = PlantBuilder()
    src, j = b.add(TorqueSource("T")), b.add(Inertia("J"))
    owc, housing = b.add(OneWayClutch("owc", initial="free")), b.add(Fixed("housing"))
    b.connect(src.flange, j.flange_a)
    b.connect(j.flange_b, owc.flange_a)
    b.connect(owc.flange_b, housing.flange)
    plant = b.build()
    J, w0, T_rev, T_fwd = 0.5, 4.0, -3.0, 2.0
    table = ([0.0, 1.5, 1.5 + 1e-9, 3.0], [T_rev, T_rev, T_fwd, T_fwd])
    res = simulate(plant, {"J.J": J}, {"T.tau": table}, 3.0, x0={"J.w": w0}, dt=0.01, options=TIGHT)
    lock, free = res.events[0], res.events[1]
    assert (lock.after, free.after) == ("locked", "free")
    assert lock.t == pytest.approx(-w0 * J / T_rev, abs=1e-6)  # w reaches zero
    holding = (res.t > lock.t + 1e-6) & (res.t < 1.5)
    assert np.all(res["J.w"][holding] == 0.0)
    np.testing.assert_allclose(res["owc.tau_hold"][holding], -T_rev, rtol=1e-12)
    assert free.t == pytest.approx(1.5, abs=1e-6)
    late = res.t > 2.0
    np.testing.assert_allclose(res["J.w"][late], T_fwd / J * (res.t[late] - 1.5), rtol=1e-6)


def test_pmdc_dynamometer_with_pid_holds_a_loaded_inertia_at_reference_speed():
    b = PlantBuilder()
    motor = b.add(PMDCMotor("dyno"))
    shaft, load = b.add(SpringDamper("shaft")), b.add(Inertia("load"))
    brake = b.add(TorqueSource("load_torque"))
    sensor, pid = b.add(SpeedSensor("speed")), b.add(PID("pid"))
    b.connect(motor.flange, shaft.flange_a)
    b.connect(shaft.flange_b, load.flange_a)
    b.connect(load.flange_b, brake.flange)
    b.connect(load.flange_b, sensor.flange)
    b.connect(sensor.w, pid.measurement)
    b.connect(pid.y, motor.v)
    plant = b.build()
    params = {
        "dyno.J": 0.05,
        "dyno.R": 0.2,
        "dyno.L": 2e-3,
        "dyno.k": 0.8,
        "shaft.c": 2e3,
        "shaft.d": 5.0,
        "load.J": 0.5,
        "pid.kp": 5.0,
        "pid.ki": 20.0,
        "pid.kd": 0.0,
    }
    w_ref = 150.0
    res = simulate(plant, params, {"pid.reference": w_ref, "load_torque.tau": -20.0}, 6.0, dt=0.01)
    steady = res.t > 4.0
    error = np.abs(res["load.w"][steady] - w_ref) / w_ref
    assert np.max(error) < 1e-3
    # in steady state the motor supplies the load torque plus nothing else
    assert res["dyno.tau_em"][-1] == pytest.approx(20.0, rel=1e-3)
