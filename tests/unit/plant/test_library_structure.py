"""Library parts: physics of small assembled plants, checked on the DAE without integration.

Each test builds a plant with :class:`PlantBuilder`, evaluates the assembled functions
(``f``, ``h``, ``signals``, ``guards``, ``energy``) at a chosen point and compares them
with the hand-derived result. Every plant is also checked for power consistency:
``d/dt (kinetic + potential) = supplied - dissipated`` along ``ẋ = f``.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping

import casadi as ca
import numpy as np
import pytest

import ptctrl.plant.library as lib
from ptctrl.errors import AssemblyError, ModeError
from ptctrl.plant import Component, ModeDae, Plant, PlantBuilder
from ptctrl.plant.library import (
    PID,
    Fixed,
    FixedT,
    ForceSource,
    FrictionClutch,
    IdealRollingWheel,
    Inertia,
    LinearDamperT,
    Mass,
    OneWayClutch,
    PMDCMotor,
    PowerSensor,
    SpeedSensor,
    TorqueSensor,
    TorqueSource,
)

RTOL = 1e-12


# -- helpers ---------------------------------------------------------------------------
class Point:
    """A numeric evaluation point (x, z, u, p) of one mode's DAE, given by names."""

    def __init__(
        self,
        plant: Plant,
        dae: ModeDae,
        x: Mapping[str, float] | None = None,
        u: Mapping[str, float] | None = None,
        p: Mapping[str, float] | None = None,
    ) -> None:
        x, u = dict(x or {}), dict(u or {})
        assert set(x) == set(dae.x_names), (sorted(x), dae.x_names)
        assert set(u) == set(dae.u_names), (sorted(u), dae.u_names)
        assert dae.is_ode
        self.dae = dae
        self.args = (
            np.array([x[n] for n in dae.x_names]),
            np.zeros(0),
            np.array([u[n] for n in dae.u_names]),
            plant.parameter_vector(p),
        )

    def _eval(self, fn: ca.Function) -> np.ndarray:
        return np.array(fn(*self.args)).ravel()

    def xdot(self) -> dict[str, float]:
        return dict(zip(self.dae.x_names, self._eval(self.dae.f), strict=True))

    def y(self, name: str) -> float:
        return float(self._eval(self.dae.h)[self.dae.y_names.index(name)])

    def signal(self, name: str) -> float:
        return float(self._eval(self.dae.signals)[self.dae.signal_names.index(name)])

    def guards(self) -> list[tuple[tuple[str, str, str], float]]:
        return list(zip(self.dae.guard_info, self._eval(self.dae.guards), strict=True))

    def energy(self) -> dict[str, float]:
        keys = ("kinetic", "potential", "dissipated", "supplied")
        return dict(zip(keys, self._eval(self.dae.energy), strict=True))

    def power_residual(self) -> float:
        """``dE/dt - (supplied - dissipated)``, relative to the largest power term."""
        d = self.dae
        stored = d.energy_expr[0] + d.energy_expr[1]
        rate = ca.mtimes(ca.jacobian(stored, d.x), d.ode_expr) if d.x.numel() else 0
        fn = ca.Function(
            "balance",
            [d.x, d.z, d.u, d.p],
            [ca.vertcat(rate, d.energy_expr[3], d.energy_expr[2])],
        )
        de, sup, dis = self._eval(fn)
        return abs(de - (sup - dis)) / max(abs(de), abs(sup), abs(dis), 1.0)


def approx(value: float) -> object:
    return pytest.approx(value, rel=RTOL, abs=1e-14)


def assert_xdot(pt: Point, expected: Mapping[str, float]) -> None:
    got = pt.xdot()
    assert set(got) == set(expected)
    for name, value in expected.items():
        assert got[name] == approx(value), name


def guard_values(pt: Point, component: str) -> dict[str, float]:
    """Guard values of ``component`` keyed by target mode."""
    return {target: g for (owner, _mode, target), g in pt.guards() if owner == component}


def drivetrain(middle: Component, *, ports: tuple[str, str] = ("flange_a", "flange_b")):
    """TorqueSource ``src`` -> Inertia ``J1`` -> ``middle`` -> Inertia ``J2``."""
    b = PlantBuilder()
    src, j1 = b.add(TorqueSource("src")), b.add(Inertia("J1"))
    part = b.add(middle)
    j2 = b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, getattr(part, ports[0]))
    b.connect(getattr(part, ports[1]), j2.flange_a)
    return b.build()


# -- FrictionClutch --------------------------------------------------------------------------
CLUTCH_P = {
    "J1.J": 0.3,
    "J2.J": 1.7,
    "clutch.mu": 0.12,
    "clutch.mu_static_ratio": 1.25,
    "clutch.r_inner": 0.08,
    "clutch.r_outer": 0.11,
    "clutch.n_faces": 6.0,
}
F_N = 2500.0
CAP = 6.0 / 2.0 * (0.08 + 0.11) * 0.12 * F_N  # C_geo * mu * F_N


@pytest.fixture(scope="module")
def clutch_plant() -> Plant:
    return drivetrain(FrictionClutch("clutch"))


def test_friction_clutch_declarations(clutch_plant: Plant) -> None:
    mode = clutch_plant.mode_variables["clutch.state"]
    assert mode.values == ("stuck", "slip_forward", "slip_backward")
    assert mode.initial == "slip_forward"
    assert not mode.commanded
    assert "clutch.f_normal" in clutch_plant.input_names
    assert clutch_plant.input_units["clutch.f_normal"] == "N"
    assert FrictionClutch("c", initial="stuck").mode_declarations()["state"].initial == "stuck"
    with pytest.raises(ModeError, match="slipping"):
        FrictionClutch("c", initial="slipping")
    decl = FrictionClutch.parameter_declarations()
    assert decl["mu_static_ratio"].check(0.9) is not None
    assert decl["mu_static_ratio"].default == 1.0


def test_friction_clutch_stuck_shares_torque(clutch_plant: Plant) -> None:
    dae = clutch_plant.dae({"clutch.state": "stuck"})
    assert dae.x_names == ("J1.w",)
    assert [info for info in dae.guard_info if info[0] == "clutch"] == [
        ("clutch", "state", "slip_forward"),
        ("clutch", "state", "slip_backward"),
    ]
    J1, J2, mus = CLUTCH_P["J1.J"], CLUTCH_P["J2.J"], CLUTCH_P["clutch.mu_static_ratio"]
    for T in (150.0, -150.0, 1e4, -1e4):
        pt = Point(
            clutch_plant, dae, {"J1.w": 40.0}, {"src.tau": T, "clutch.f_normal": F_N}, CLUTCH_P
        )
        assert_xdot(pt, {"J1.w": T / (J1 + J2)})
        tau_c = T * J2 / (J1 + J2)
        assert pt.signal("clutch.tau_c") == approx(tau_c)
        assert pt.signal("clutch.flange_b.tau") == approx(-tau_c)
        assert pt.signal("clutch.w_rel") == 0.0
        g = guard_values(pt, "clutch")
        assert g["slip_forward"] == approx(mus * CAP - tau_c)
        assert g["slip_backward"] == approx(mus * CAP + tau_c)
        # small torque holds; a large one breaks loose in its own direction only
        holds = abs(tau_c) <= mus * CAP
        assert (g["slip_forward"] >= 0) == (holds or T < 0)
        assert (g["slip_backward"] >= 0) == (holds or T > 0)
        assert pt.energy()["dissipated"] == 0.0
        assert pt.power_residual() < 1e-12


@pytest.mark.parametrize(("state", "sign"), [("slip_forward", 1.0), ("slip_backward", -1.0)])
def test_friction_clutch_slip(clutch_plant: Plant, state: str, sign: float) -> None:
    dae = clutch_plant.dae({"clutch.state": state})
    assert dae.x_names == ("J1.w", "J2.w")
    assert [info for info in dae.guard_info if info[0] == "clutch"] == [
        ("clutch", "state", "stuck")
    ]
    J1, J2, T = CLUTCH_P["J1.J"], CLUTCH_P["J2.J"], 200.0
    for w1, w2 in ((50.0, 20.0), (20.0, 50.0)):
        pt = Point(
            clutch_plant,
            dae,
            {"J1.w": w1, "J2.w": w2},
            {"src.tau": T, "clutch.f_normal": F_N},
            CLUTCH_P,
        )
        tau_c = sign * CAP
        assert_xdot(pt, {"J1.w": (T - tau_c) / J1, "J2.w": tau_c / J2})
        assert pt.signal("clutch.tau_c") == approx(tau_c)
        assert pt.signal("clutch.w_rel") == approx(w1 - w2)
        (guard,) = guard_values(pt, "clutch").values()
        assert guard == approx(sign * (w1 - w2))
        assert (guard >= 0) == (sign * (w1 - w2) > 0)
        assert pt.energy()["dissipated"] == approx(tau_c * (w1 - w2))
        assert pt.power_residual() < 1e-12


def test_friction_clutch_negative_normal_force_transmits_nothing(clutch_plant: Plant) -> None:
    dae = clutch_plant.dae({"clutch.state": "slip_forward"})
    pt = Point(
        clutch_plant,
        dae,
        {"J1.w": 5.0, "J2.w": 1.0},
        {"src.tau": 30.0, "clutch.f_normal": -1e3},
        CLUTCH_P,
    )
    assert_xdot(pt, {"J1.w": 30.0 / CLUTCH_P["J1.J"], "J2.w": 0.0})
    assert pt.signal("clutch.tau_c") == 0.0


# -- OneWayClutch ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def stator_plant() -> Plant:
    """Torque on a stator inertia held by a one-way clutch against the housing."""
    b = PlantBuilder()
    src, stator = b.add(TorqueSource("src")), b.add(Inertia("stator"))
    owc, housing = b.add(OneWayClutch("owc")), b.add(Fixed("housing"))
    b.connect(src.flange, stator.flange_a)
    b.connect(stator.flange_b, owc.flange_a)
    b.connect(owc.flange_b, housing.flange)
    return b.build()


def test_one_way_clutch_locked_holds_reverse_torque(stator_plant: Plant) -> None:
    assert stator_plant.default_modes() == {"owc.state": "locked"}
    dae = stator_plant.dae({"owc.state": "locked"})
    assert dae.x_names == ()
    assert dae.guard_info == (("owc", "state", "free"),)
    p = {"stator.J": 0.02, "owc.tau_threshold": 0.1}
    for T in (-40.0, -1e-3, 0.05, 0.2, 40.0):
        pt = Point(stator_plant, dae, {}, {"src.tau": T}, p)
        assert pt.xdot() == {}
        assert pt.signal("owc.tau_hold") == approx(-T)  # reaction to the applied torque
        assert pt.signal("owc.flange_a.tau") == approx(T)
        assert pt.signal("stator.w") == 0.0
        (guard,) = guard_values(pt, "owc").values()
        assert guard == approx(-T + 0.1)
        # holds against reverse torque, tolerates forward torque up to the threshold
        assert (guard >= 0) == (T <= 0.1)
        assert pt.power_residual() < 1e-12


def test_one_way_clutch_free_overruns(stator_plant: Plant) -> None:
    dae = stator_plant.dae({"owc.state": "free"})
    assert dae.x_names == ("stator.w",)
    assert dae.guard_info == (("owc", "state", "locked"),)
    for w in (3.0, -3.0):
        pt = Point(stator_plant, dae, {"stator.w": w}, {"src.tau": 1.5}, {"stator.J": 0.02})
        assert_xdot(pt, {"stator.w": 1.5 / 0.02})
        assert pt.signal("owc.tau_hold") == 0.0
        assert pt.signal("owc.w_rel") == approx(w)
        (guard,) = guard_values(pt, "owc").values()
        assert guard == approx(w)
        assert (guard >= 0) == (w > 0)


def test_one_way_clutch_locked_to_moving_outer_race() -> None:
    plant = drivetrain(OneWayClutch("owc"))
    dae = plant.dae({"owc.state": "locked"})
    assert dae.x_names == ("J1.w",)
    p = {"J1.J": 0.5, "J2.J": 1.5}
    pt = Point(plant, dae, {"J1.w": 10.0}, {"src.tau": -8.0}, p)
    assert_xdot(pt, {"J1.w": -8.0 / 2.0})
    # J2 (outer race) is dragged backwards by -6 N·m; the inner race feels +6 N·m
    assert pt.signal("owc.tau_hold") == approx(6.0)
    assert pt.power_residual() < 1e-12


# -- PMDCMotor -------------------------------------------------------------------------------
MOTOR_P = {"m.J": 0.04, "m.R": 0.8, "m.L": 3e-3, "m.k": 0.6, "m.d": 2e-3}


def motor_with_load(drive: str) -> Plant:
    b = PlantBuilder()
    motor, load = b.add(PMDCMotor("m", drive=drive)), b.add(TorqueSource("load"))
    b.connect(motor.flange, load.flange)
    return b.build()


def test_pmdc_voltage_drive() -> None:
    plant = motor_with_load("voltage")
    dae = plant.dae()
    assert dae.x_names == ("m.w", "m.i_a")
    assert dae.y_names == ("m.i", "m.tau_em")
    assert plant.input_units == {"m.v": "V", "load.tau": "N*m"}
    J, R, L, k, d = (MOTOR_P[f"m.{n}"] for n in ("J", "R", "L", "k", "d"))
    w, i, v, TL = 150.0, 12.0, 48.0, -5.0
    pt = Point(plant, dae, {"m.w": w, "m.i_a": i}, {"m.v": v, "load.tau": TL}, MOTOR_P)
    assert_xdot(pt, {"m.w": (k * i - d * w + TL) / J, "m.i_a": (v - R * i - k * w) / L})
    assert pt.y("m.i") == approx(i)
    assert pt.y("m.tau_em") == approx(k * i)
    e = pt.energy()
    assert e["kinetic"] == approx(0.5 * J * w**2)
    assert e["potential"] == approx(0.5 * L * i**2)
    assert e["dissipated"] == approx(R * i**2 + d * w**2)
    assert e["supplied"] == approx(v * i + TL * w)
    assert pt.power_residual() < 1e-12
    # the kinetic metric holds the motion state only (½Li² is not kinetic)
    W = plant.kinetic_metric(plant.parameter_vector(MOTOR_P))
    np.testing.assert_allclose(W, np.diag([J, 0.0]), rtol=RTOL)


def test_pmdc_current_drive() -> None:
    plant = motor_with_load("current")
    dae = plant.dae()
    assert dae.x_names == ("m.w",)
    assert set(dae.u_names) == {"m.i_cmd", "load.tau"}
    J, R, k, d = (MOTOR_P[f"m.{n}"] for n in ("J", "R", "k", "d"))
    w, i, TL = -80.0, 20.0, 3.0
    pt = Point(plant, dae, {"m.w": w}, {"m.i_cmd": i, "load.tau": TL}, MOTOR_P)
    assert_xdot(pt, {"m.w": (k * i - d * w + TL) / J})
    assert pt.y("m.i") == approx(i)
    assert pt.y("m.tau_em") == approx(k * i)
    assert pt.energy()["supplied"] == approx((R * i + k * w) * i + TL * w)
    assert pt.power_residual() < 1e-12
    with pytest.raises(AssemblyError, match="drive"):
        PMDCMotor("m", drive="pwm")


def test_pmdc_drives_a_rigid_load_as_one_state() -> None:
    b = PlantBuilder()
    motor, load = b.add(PMDCMotor("m", drive="current")), b.add(Inertia("load"))
    b.connect(motor.flange, load.flange_a)
    plant = b.build()
    dae = plant.dae()
    assert dae.x_names == ("m.w",)
    pt = Point(plant, dae, {"m.w": 10.0}, {"m.i_cmd": 5.0}, {**MOTOR_P, "load.J": 0.16})
    assert_xdot(pt, {"m.w": (0.6 * 5.0 - 2e-3 * 10.0) / (0.04 + 0.16)})
    assert pt.signal("load.flange_a.tau") == approx(0.16 * (0.6 * 5.0 - 2e-3 * 10.0) / 0.2)


# -- PID -------------------------------------------------------------------------------------
PID_P = {"pid.kp": 2.5, "pid.ki": 4.0, "pid.kd": 0.3, "pid.T_d": 0.02}


def test_pid_standalone() -> None:
    b = PlantBuilder()
    b.add(PID("pid"))
    plant = b.build()
    dae = plant.dae()
    assert dae.x_names == ("pid.integral", "pid.e_filt")
    assert set(dae.u_names) == {"pid.reference", "pid.measurement"}
    assert dae.y_names == ("pid.y",)
    ref, meas, xi, xf = 3.0, 1.2, 0.7, 0.4
    e = ref - meas
    pt = Point(
        plant,
        dae,
        {"pid.integral": xi, "pid.e_filt": xf},
        {"pid.reference": ref, "pid.measurement": meas},
        PID_P,
    )
    ed = (e - xf) / PID_P["pid.T_d"]
    assert_xdot(pt, {"pid.integral": e, "pid.e_filt": ed})
    assert pt.signal("pid.e") == approx(e)
    expected = PID_P["pid.kp"] * e + PID_P["pid.ki"] * xi + PID_P["pid.kd"] * ed
    assert pt.y("pid.y") == approx(expected)


def test_pid_speed_loop() -> None:
    """PID -> TorqueSource -> Inertia, SpeedSensor -> PID.measurement."""
    b = PlantBuilder()
    pid, src = b.add(PID("pid")), b.add(TorqueSource("src"))
    j, sensor = b.add(Inertia("J")), b.add(SpeedSensor("speed"))
    b.connect(pid.y, src.tau)
    b.connect(src.flange, j.flange_a)
    b.connect(j.flange_b, sensor.flange)
    b.connect(sensor.w, pid.measurement)
    plant = b.build()
    dae = plant.dae()
    assert dae.u_names == ("pid.reference",)
    w, xi, xf, ref = 8.0, -0.5, 1.0, 10.0
    pt = Point(
        plant,
        dae,
        {"J.w": w, "pid.integral": xi, "pid.e_filt": xf},
        {"pid.reference": ref},
        {**PID_P, "J.J": 0.25},
    )
    e = ref - w
    ed = (e - xf) / PID_P["pid.T_d"]
    y = PID_P["pid.kp"] * e + PID_P["pid.ki"] * xi + PID_P["pid.kd"] * ed
    assert_xdot(pt, {"J.w": y / 0.25, "pid.integral": e, "pid.e_filt": ed})
    assert pt.y("speed.w") == approx(w)


# -- sensors ---------------------------------------------------------------------------------
def test_speed_sensor_does_not_load_its_node() -> None:
    b = PlantBuilder()
    src, j, sensor = b.add(TorqueSource("src")), b.add(Inertia("J")), b.add(SpeedSensor("s"))
    b.connect(src.flange, j.flange_a)
    b.connect(j.flange_b, sensor.flange)
    plant = b.build()
    pt = Point(plant, plant.dae(), {"J.w": -4.0}, {"src.tau": 3.0}, {"J.J": 1.5})
    assert_xdot(pt, {"J.w": 2.0})
    assert pt.y("s.w") == approx(-4.0)
    assert pt.signal("s.flange.tau") == 0.0


@pytest.mark.parametrize("cls", [TorqueSensor, PowerSensor])
def test_series_sensors_pass_torque(cls: type[Component]) -> None:
    plant = drivetrain(cls("sensor"))
    dae = plant.dae()
    assert dae.x_names == ("J1.w",)
    T, J1, J2, w = 12.0, 0.4, 1.2, 30.0
    pt = Point(plant, dae, {"J1.w": w}, {"src.tau": T}, {"J1.J": J1, "J2.J": J2})
    assert_xdot(pt, {"J1.w": T / (J1 + J2)})
    tau = T * J2 / (J1 + J2)  # what J1 passes on to accelerate J2
    if cls is TorqueSensor:
        assert pt.y("sensor.tau") == approx(tau)
    else:
        assert pt.y("sensor.power") == approx(tau * w)
    assert pt.power_residual() < 1e-12


# -- translational ---------------------------------------------------------------------------
def test_mass_with_damper_to_ground() -> None:
    b = PlantBuilder()
    force, mass = b.add(ForceSource("F")), b.add(Mass("m"))
    damper, ground = b.add(LinearDamperT("damper")), b.add(FixedT("ground"))
    b.connect(force.flange, mass.flange_a)
    b.connect(mass.flange_b, damper.flange_a)
    b.connect(damper.flange_b, ground.flange)
    plant = b.build()
    dae = plant.dae()
    assert dae.x_names == ("m.v",)
    m, d, F, v = 1200.0, 35.0, 500.0, 12.0
    pt = Point(plant, dae, {"m.v": v}, {"F.f": F}, {"m.m": m, "damper.d": d})
    assert_xdot(pt, {"m.v": (F - d * v) / m})
    assert pt.signal("damper.f") == approx(-d * v)
    e = pt.energy()
    assert e["kinetic"] == approx(0.5 * m * v**2)
    assert e["dissipated"] == approx(d * v**2)
    assert pt.power_residual() < 1e-12


def test_fixed_translational_holds_a_mass() -> None:
    b = PlantBuilder()
    force, mass, ground = b.add(ForceSource("F")), b.add(Mass("m")), b.add(FixedT("ground"))
    b.connect(force.flange, mass.flange_a)
    b.connect(mass.flange_b, ground.flange)
    plant = b.build()
    dae = plant.dae()
    assert dae.x_names == ()
    pt = Point(plant, dae, {}, {"F.f": 70.0}, {"m.m": 3.0})
    assert pt.signal("ground.flange.f") == approx(70.0)  # the reaction the ground takes


def test_rolling_wheel_drives_a_mass() -> None:
    b = PlantBuilder()
    src, wheel_j = b.add(TorqueSource("src")), b.add(Inertia("Jw"))
    wheel, car = b.add(IdealRollingWheel("wheel")), b.add(Mass("car"))
    b.connect(src.flange, wheel_j.flange_a)
    b.connect(wheel_j.flange_b, wheel.flange)
    b.connect(wheel.flange_t, car.flange_a)
    plant = b.build()
    dae = plant.dae()
    assert dae.x_names == ("Jw.w",)
    T, J, r, m, w = 900.0, 1.8, 0.31, 1500.0, 20.0
    p = {"Jw.J": J, "wheel.r": r, "car.m": m}
    pt = Point(plant, dae, {"Jw.w": w}, {"src.tau": T}, p)
    w_dot = T / (J + m * r**2)
    assert_xdot(pt, {"Jw.w": w_dot})
    assert r * w_dot == approx(T * r / (J + m * r**2))  # vehicle acceleration
    assert pt.signal("car.v") == approx(r * w)
    assert pt.signal("car.flange_a.f") == approx(m * r * w_dot)  # force pushing the car
    assert pt.signal("wheel.flange_t.f") == approx(-m * r * w_dot)
    assert pt.signal("wheel.flange.tau") == approx(m * r**2 * w_dot)
    xf = np.array(dae.expand(pt.args[0], pt.args[3])).ravel()
    np.testing.assert_allclose(xf, [w, r * w], rtol=RTOL)
    assert pt.energy()["kinetic"] == approx(0.5 * (J + m * r**2) * w**2)
    assert pt.power_residual() < 1e-12


# -- declarations ----------------------------------------------------------------------------
NEW_PARTS = [
    FrictionClutch,
    OneWayClutch,
    PID,
    PMDCMotor,
    SpeedSensor,
    TorqueSensor,
    PowerSensor,
    Mass,
    IdealRollingWheel,
    FixedT,
    LinearDamperT,
]


def test_library_exports_every_part() -> None:
    assert sorted(lib.__all__) == sorted(set(lib.__all__))
    for name in lib.__all__:
        obj = getattr(lib, name)
        assert inspect.isclass(obj), name
        assert issubclass(obj, Component), name
    assert {cls.__name__ for cls in NEW_PARTS} <= set(lib.__all__)


@pytest.mark.parametrize("cls", NEW_PARTS, ids=lambda c: c.__name__)
def test_parts_are_documented(cls: type[Component]) -> None:
    assert cls.__doc__
    assert len(cls.__doc__.strip()) > 40
    for name, decl in cls.parameter_declarations().items():
        assert decl.unit, name
        assert decl.doc, name
        assert decl.default is not None, name
        assert decl.check(decl.default) is None, name
