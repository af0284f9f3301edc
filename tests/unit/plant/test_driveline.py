"""Gearbox, brake, tire and vehicle against hand calculations."""

import numpy as np
import pytest

from ptctrl.errors import CycleError, ParameterError
from ptctrl.plant import PlantBuilder
from ptctrl.plant.driveline import AutomaticGearbox, DiscBrake, Tire, Vehicle
from ptctrl.plant.library import Inertia, TorqueSource
from ptctrl.sim import SolverOptions, simulate

TIGHT = SolverOptions(rtol=1e-10, atol=1e-12)
ROAD = {"vehicle.grade": 0.0, "vehicle.wind": 0.0}


def _gearbox_rig():
    b = PlantBuilder()
    src, j_in = b.add(TorqueSource("T")), b.add(Inertia("J_in"))
    gb, j_out = b.add(AutomaticGearbox("gearbox")), b.add(Inertia("J_out"))
    b.connect(src.flange, j_in.flange_a)
    b.connect(j_in.flange_b, gb.flange_a)
    b.connect(gb.flange_b, j_out.flange_a)
    return b.build()


@pytest.mark.parametrize(("gear", "ratio", "eff"), [("1", 2.8, 0.94), ("4", 0.8, 0.98)])
def test_engaged_gear_reflects_inertia_with_efficiency(gear, ratio, eff):
    plant = _gearbox_rig()
    p = plant.parameter_vector({"J_in.J": 0.1, "J_out.J": 5.0})
    dae = plant.dae({"gearbox.gear": gear})
    assert dae.x_names == ("J_in.w",)
    # forward power flow: T = (J_in + J_out/(eff n²)) ẇ_in, the efficiency faded to 1
    # below w_band = 1 rad/s as eff_w = 1 - (1 - eff) w²/(w² + 1)
    w = 10.0
    eff_w = 1 - (1 - eff) * w**2 / (w**2 + 1.0)
    expected = 20.0 / (0.1 + 5.0 / (eff_w * ratio**2))
    assert float(dae.f([w], [], [20.0], p)) == pytest.approx(expected, rel=1e-13)


def test_neutral_decouples_input_and_output():
    plant = _gearbox_rig()
    dae = plant.dae({"gearbox.gear": "N"})
    p = plant.parameter_vector({"J_in.J": 0.1, "J_out.J": 5.0})
    xdot = np.array(dae.f([10.0, 3.0], [], [2.0], p)).ravel()
    np.testing.assert_allclose(xdot, [20.0, 0.0], rtol=1e-14)


def test_upshift_slips_then_locks_without_a_speed_jump():
    plant = _gearbox_rig()
    params = {"J_in.J": 0.1, "J_out.J": 5.0, "gearbox.shift_capacity": 150.0}
    res = simulate(
        plant,
        params,
        {"T.tau": 50.0},
        1.0,
        x0={"J_in.w": 280.0},
        dt=1e-3,
        modes={"gearbox.gear": "1"},
        mode_schedule=[(0.2, {"gearbox.gear": "2", "gearbox.phase": "slip_up"})],
        options=TIGHT,
    )
    w_in = res["J_in.w"]
    assert np.max(np.abs(np.diff(w_in))) < 5.0  # 1 ms steps: continuous, no jump
    lock = [e for e in res.events if e.path == "gearbox.phase" and e.after == "engaged"]
    assert len(lock) == 1
    assert lock[0].t > 0.2
    after = res.t > lock[0].t + 1e-6
    np.testing.assert_allclose(w_in[after], 1.6 * res["J_out.w"][after], rtol=1e-9)
    # during the slip the output receives eff · capacity
    slipping = (res.t > 0.21) & (res.t < lock[0].t - 1e-3)
    np.testing.assert_allclose(res["gearbox.flange_b.tau"][slipping], -0.94 * 150.0, rtol=1e-9)


def _vehicle_rig(with_brake: bool):
    b = PlantBuilder()
    wheel, tire, veh = b.add(Inertia("wheel")), b.add(Tire("tire")), b.add(Vehicle("vehicle"))
    src = b.add(TorqueSource("T"))
    b.connect(src.flange, wheel.flange_a)
    b.connect(wheel.flange_b, tire.flange)
    b.connect(tire.flange_t, veh.flange)
    if with_brake:
        brake = b.add(DiscBrake("brake"))
        b.connect(wheel.flange_b, brake.flange)
    return b.build()


def test_coast_down_deceleration_is_road_load_over_mass():
    plant = _vehicle_rig(with_brake=False)
    params = {"vehicle.m": 1417.0, "wheel.J": 1.5}
    v0 = 25.0
    res = simulate(
        plant,
        params,
        {"T.tau": 0.0, **ROAD},
        2.0,
        x0={"vehicle.v": v0, "wheel.w": v0 / 0.3},
        dt=0.01,
        options=TIGHT,
    )
    m, r = 1417.0, 0.3
    road = 0.012 * m * 9.81 * np.tanh(v0 / 0.05) + 0.5 * 0.35 * 1.2 * 2.58 * v0**2
    # wheel inertia adds J/r² to the coasting mass once the tire has settled
    a0 = -road / (m + 1.5 / r**2)
    a_mid = res.at(1.0)["vehicle.a"]
    assert a_mid == pytest.approx(a0, rel=0.03)  # road load falls as v drops by ~1 m/s


def test_tire_settles_to_the_slip_ratio_of_eq_5_9():
    plant = _vehicle_rig(with_brake=False)
    dae = plant.dae()
    p = plant.parameter_vector({"tire.sigma": 0.25, "tire.zeta0": 0.1})
    v, w = 20.0, 20.0 / 0.3 * 1.01
    x = np.zeros(len(dae.x_names))
    names = list(dae.x_names)
    x[names.index("vehicle.v")], x[names.index("wheel.w")] = v, w
    # steady deflection: δ = σ (r w − v)/|v|
    x[names.index("tire.delta")] = 0.25 * (0.3 * w - v) / v
    xdot = np.array(dae.f(x, [], [0.0, 0.0, 0.0], p)).ravel()
    # |v| is smoothed over v_eps = 1e-3 m/s: a relative error v_eps/v on the relaxation
    assert abs(xdot[names.index("tire.delta")]) < 2e-3 / v * (0.3 * w - v)
    sig = dict(
        zip(dae.signal_names, np.array(dae.signals(x, [], [0, 0, 0], p)).ravel(), strict=True)
    )
    assert sig["tire.slip"] == pytest.approx(0.01, rel=1e-4)


def test_brake_holds_the_car_on_a_ten_percent_grade():
    plant = _vehicle_rig(with_brake=True)
    grade = np.arctan(0.10)
    res = simulate(
        plant,
        {},
        {"T.tau": 0.0, "brake.command": 0.5, "vehicle.grade": grade, "vehicle.wind": 0.0},
        10.0,
        dt=0.01,
        modes={"brake.state": "stuck"},
    )
    assert set(res.mode("brake.state")) == {"stuck"}
    assert np.max(np.abs(res["vehicle.v"][res.t > 3.0])) < 1e-4
    assert abs(res["vehicle.s"][-1]) < 0.01  # settles within a centimetre


def test_gear_ratio_of_zero_and_negative_mass_are_parameter_errors():
    plant = _gearbox_rig()
    with pytest.raises(ParameterError, match=r"gearbox\.ratio_2.*must be > 0"):
        plant.parameter_vector({"gearbox.ratio_2": 0.0})
    with pytest.raises(ParameterError, match=r"vehicle\.m.*must be > 0"):
        _vehicle_rig(False).parameter_vector({"vehicle.m": -10.0})


def test_cycle_files_are_validated(tmp_path):
    from ptctrl.cycles import load_cycle

    bad_time = tmp_path / "bad_time.csv"
    bad_time.write_text("time_s,speed_kmh\n0,0\n2,10\n1,12\n")
    with pytest.raises(CycleError, match=r"time must increase; sample 3 has 1 s after 2 s"):
        load_cycle(bad_time)
    bad_speed = tmp_path / "bad_speed.csv"
    bad_speed.write_text("time_s,speed_kmh\n0,0\n1,nan\n2,3\n")
    with pytest.raises(CycleError, match=r"speed is not finite at t = 1 s"):
        load_cycle(bad_speed)
    with pytest.raises(CycleError, match="neither a standard cycle"):
        load_cycle("ftp99")
    udds = load_cycle("udds")
    assert udds.distance / 1e3 == pytest.approx(11.99, abs=0.01)  # EPA figure
    seg = udds.segment(20.0, 60.0)
    assert seg.duration == pytest.approx(60.0)
