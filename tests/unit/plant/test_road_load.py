"""The road load exists once: the plant's vehicle, the drivers' feed-forward, the DP and the
quasi-static model all take it from :class:`~ptctrl.plant.driveline.RoadLoad`."""

import casadi as ca
import numpy as np
import pytest

from ptctrl.cycles import DriveCycle
from ptctrl.errors import ParameterError
from ptctrl.mpc.dp import road_load
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.throttle_mpc import ThrottleMpc
from ptctrl.plant import PlantBuilder
from ptctrl.plant.driveline import RoadLoad, Vehicle
from ptctrl.plant.library import Inertia, TorqueSource
from ptctrl.plant.library.translational import IdealRollingWheel
from ptctrl.powertrain import baseline_controller, default_parameters

CYCLE = DriveCycle("ramp", np.array([0.0, 10.0]), np.array([0.0, 10.0]))
SPEED = 20.0  # m/s


def _plant_forces(params, v=SPEED, grade=0.0):
    """``(F_roll, F_aero, F_grav)`` [N] of the plant's Vehicle equations at speed ``v``."""
    b = PlantBuilder()
    src, wheel = b.add(TorqueSource("T")), b.add(Inertia("wheel"))
    tire, vehicle = b.add(IdealRollingWheel("tire")), b.add(Vehicle("vehicle"))
    b.connect(src.flange, wheel.flange_a)
    b.connect(wheel.flange_b, tire.flange)
    b.connect(tire.flange_t, vehicle.flange)
    plant = b.build()
    dae = plant.dae()
    known = set(plant.parameter_names)
    p = plant.parameter_vector({k: v_ for k, v_ in params.items() if k in known})
    r = float(p[plant.parameter_names.index("tire.r")])
    x = [v / r if n == "wheel.w" else 0.0 for n in dae.x_names]
    u = {"T.tau": 0.0, "vehicle.grade": grade, "vehicle.wind": 0.0}
    sig = np.array(dae.signals(x, [], [u[n] for n in dae.u_names], p)).ravel()
    value = dict(zip(dae.signal_names, sig, strict=True))
    assert value["vehicle.v"] == pytest.approx(v, rel=1e-12)
    return value["vehicle.F_roll"], value["vehicle.F_aero"], value["vehicle.F_grav"]


def _throttle_mpc_feed_forward(params):
    # a short horizon without JIT: only the feed-forward is looked at, built in < 1 s
    problem = MpcProblem(horizon=2, solver_options={"jit": False})
    driver = ThrottleMpc(CYCLE, problem, params=params).driver
    return driver.mass, driver.road_load


@pytest.mark.parametrize("rho_air", [1.2, 1.0])
def test_feed_forwards_follow_the_plants_air_density(rho_air):
    params = default_parameters(overrides={"vehicle.rho_air": rho_air})
    f_roll, f_aero, _ = _plant_forces(params)
    # the plant's smoothed |v| (sqrt(v² + 1e-6)) is |v| to 1.3e-9 at 20 m/s
    baseline = baseline_controller(CYCLE, params).driver
    for mass, (f0, f2) in (
        (baseline.mass, baseline.road_load),
        _throttle_mpc_feed_forward({"vehicle.rho_air": rho_air}),
        road_load(params),
    ):
        assert mass == params["vehicle.m"]
        assert f2 * SPEED**2 == pytest.approx(f_aero, rel=3e-9)
        assert f0 == pytest.approx(f_roll, rel=1e-12)  # tanh(v/v_r) = 1 at speed


def test_a_lower_air_density_lowers_plant_drag_and_feed_forward_alike():
    thin = default_parameters(overrides={"vehicle.rho_air": 1.0})
    ratio = _plant_forces(thin)[1] / _plant_forces(default_parameters())[1]
    assert ratio == pytest.approx(1.0 / 1.2, rel=1e-12)
    f2_thin = baseline_controller(CYCLE, thin).driver.road_load[1]
    f2 = baseline_controller(CYCLE, default_parameters()).driver.road_load[1]
    assert f2_thin / f2 == pytest.approx(ratio, rel=1e-12)


def test_road_load_matches_the_plant_on_a_grade_and_in_numpy_and_casadi():
    params = default_parameters(overrides={"vehicle.m": 1550.0, "vehicle.c_r": 0.015})
    road = RoadLoad.from_parameters(params)
    grade = 0.05
    f_roll, f_aero, f_grav = _plant_forces(params, v=3.0, grade=grade)
    assert road.rolling(3.0, grade) == pytest.approx(f_roll, rel=1e-14)
    assert road.aerodynamic(3.0) == pytest.approx(f_aero, rel=1e-14)
    assert road.gravity(grade) == pytest.approx(f_grav, rel=1e-14)
    v = ca.SX.sym("v")
    symbolic = ca.Function("F", [v], [road.rolling(v, grade) + road.aerodynamic(v)])
    assert float(symbolic(3.0)) == pytest.approx(f_roll + f_aero, rel=1e-14)
    speeds = np.array([-2.0, 0.0, 3.0])
    np.testing.assert_allclose(
        road.aerodynamic(speeds, smoothing=0.0), road.f2 * speeds * np.abs(speeds), rtol=1e-15
    )


def test_missing_vehicle_values_take_the_declared_defaults():
    road = RoadLoad.from_parameters({"vehicle.rho_air": 1.0})
    assert road.m == Vehicle.m.default
    assert road.rho_air == 1.0
    assert road.f2 == pytest.approx(0.5 * Vehicle.c_d.default * Vehicle.A_front.default)


def test_a_parameter_without_value_or_default_is_a_clear_error(monkeypatch):
    declared = Vehicle.parameter_declarations()
    declared["m"] = type(declared["m"])("kg", default=None)
    monkeypatch.setattr(Vehicle, "parameter_declarations", classmethod(lambda cls: declared))
    with pytest.raises(ParameterError, match=r"vehicle\.m"):
        RoadLoad.from_parameters({})
