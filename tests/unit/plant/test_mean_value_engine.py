"""Mean-value SI engine: gas relations, WOT calibration, idle control, energy balance, data.

The gas-exchange functions are checked at their joins (closed/open throttle, critical and
near-1 pressure ratios); the component through small plants: the engine driving a
:class:`TorqueSource` load (trim of the WOT curve), an unloaded engine and one loaded by a
torque-converter-like quadratic drag at idle (simulation), and a WOT run-up whose energy
balance must close.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ptctrl.errors import ParameterError
from ptctrl.linearize import TrimProblem, find_operating_point, linearize
from ptctrl.plant import Component, PlantBuilder
from ptctrl.plant.component import Equations, Parameter
from ptctrl.plant.engine import MeanValueEngine, gas
from ptctrl.plant.library import TorqueSource
from ptctrl.plant.parameters import load_parameters, packaged_parameter_file
from ptctrl.sim import SolverOptions, simulate
from ptctrl.sim.result import EnergyBalance

RPM = math.pi / 30.0
D, PIN, PSI0 = 0.06, 0.01, math.radians(7.0)
V_D = 4 * math.pi / 4 * 0.085**2 * 0.1
SPARK_IDLE = 0.42  # about MBT at idle [rad]
LHV = 44.3e6  # J/kg, the notes' iso-octane


def _fn(expr_of, n_in: int = 1) -> ca.Function:
    """CasADi function of scalar inputs returning (value, gradient)."""
    xs = [ca.SX.sym(f"x{i}") for i in range(n_in)]
    e = expr_of(*xs)
    return ca.Function("f", xs, [e, ca.gradient(e, ca.vertcat(*xs))])


def _val(fn: ca.Function, *args: float) -> tuple[float, np.ndarray]:
    v, g = fn(*args)
    return float(v), np.array(g).ravel()


# -- gas relations ---------------------------------------------------------------------------
def test_throttle_area_closed_open_and_joins():
    leak = 4e-6
    area = _fn(lambda p: gas.throttle_area(p, D, PIN, PSI0, leak))
    a0, s0 = _val(area, PSI0)
    assert a0 == pytest.approx(leak, rel=1e-9)  # closed plate: only the leak
    assert s0[0] > 0  # opens with a finite slope (no half-slope at the join)
    # wide open: the notes' pi D^2/4 - d D (thin-pin form of the exact pin shadow)
    a90, s90 = _val(area, math.pi / 2)
    assert a90 - leak == pytest.approx(float(gas.throttle_open_area(D, PIN)), rel=1e-12)
    assert a90 - leak == pytest.approx(math.pi * D**2 / 4 - PIN * D, rel=5e-3)
    assert s90[0] == 0.0
    # C1 join at psi_max, monotone in between, never below half the leak when closed harder
    psi_max = math.acos(PIN / D * math.cos(PSI0))
    below, above = _val(area, psi_max - 1e-7), _val(area, psi_max + 1e-7)
    assert below[0] == pytest.approx(above[0], rel=1e-9)
    assert above[1][0] == 0.0
    # the slope below psi_max vanishes like sqrt(psi_max - psi): C1, not C2
    slopes = [_val(area, psi_max - h)[1][0] for h in (1e-5, 1e-7, 1e-9)]
    assert slopes[0] > slopes[1] > slopes[2] > 0
    assert slopes[2] < 1e-3 * s0[0]
    grid = np.linspace(PSI0, math.pi / 2, 200)
    values = np.array([_val(area, p)[0] for p in grid])
    assert np.all(np.diff(values) >= -1e-15)
    assert _val(area, 0.0)[0] > 0.5 * leak - 1e-12
    assert _val(area, PSI0 - 1e-7)[1][0] == pytest.approx(s0[0], rel=1e-3)
    # the command map: 0 -> psi_0, 1 -> 90 deg
    assert float(gas.throttle_angle(0.0, PSI0)) == PSI0
    assert float(gas.throttle_angle(1.0, PSI0)) == pytest.approx(math.pi / 2)


def test_flow_function_continuous_at_critical_ratio_and_near_one():
    flow = _fn(lambda p: gas.flow_function(p))
    pc = float(gas.critical_pressure_ratio(1.4))
    assert pc == pytest.approx(0.5283, abs=1e-4)
    choked = math.sqrt(1.4) * (2 / 2.4) ** (2.4 / 0.8)
    for x in (pc - 1e-9, pc + 1e-9):
        v, g = _val(flow, x)
        assert v == pytest.approx(choked, rel=1e-8)  # continuous: corrected subsonic branch
        assert abs(g[0]) < 1e-6  # and C1 (maximum of the subsonic branch)
    lo, hi = _val(flow, gas.PI_LIN - 1e-9), _val(flow, gas.PI_LIN + 1e-9)
    assert lo[0] == pytest.approx(hi[0], rel=1e-7)
    assert lo[1][0] == pytest.approx(hi[1][0], rel=1e-6)
    v1, g1 = _val(flow, 1.0)
    assert v1 == 0.0
    assert np.isfinite(g1[0])
    assert g1[0] < 0
    grid = np.linspace(0.0, 1.2, 1201)
    out = np.array([_val(flow, x) for x in grid], dtype=object)
    assert all(np.isfinite(v) and np.all(np.isfinite(g)) for v, g in out)


def test_orifice_flow_both_directions_is_c1_with_zero_flow_at_equal_pressure():
    f = _fn(lambda pa, pb: gas.orifice_flow(1e-4, pa, 293.0, pb, 400.0), n_in=2)
    v, g = _val(f, 1e5, 1e5)
    assert v == 0.0
    assert np.all(np.isfinite(g))
    left, right = _val(f, 1e5, 1e5 - 1e-3), _val(f, 1e5, 1e5 + 1e-3)
    np.testing.assert_allclose(left[1], right[1], rtol=1e-6)
    np.testing.assert_allclose(left[1], g, rtol=1e-6)
    assert g[0] > 0
    assert g[1] < 0
    # forward choked flow is the textbook value
    mdot = _val(f, 1e5, 0.3e5)[0]
    pc = gas.critical_pressure_ratio(1.4)
    assert float(pc) > 0.3
    expected = 1e-4 * 1e5 / math.sqrt(287 * 293) * math.sqrt(1.4) * (2 / 2.4) ** 3
    assert mdot == pytest.approx(expected, rel=1e-6)
    assert _val(f, 0.3e5, 1e5)[0] < 0  # reverse
    for pa, pb in [(1e5, 0.0 + 1.0), (2e3, 1e5), (1e5, 0.99e5), (1e5, 1.2e5)]:
        v, g = _val(f, pa, pb)
        assert np.isfinite(v)
        assert np.all(np.isfinite(g))


def test_volumetric_efficiency_and_speed_density():
    n = 3000.0
    w = n * RPM
    eta_n = 0.72 + 1.03e-4 * n - 1.47e-8 * n**2
    assert float(gas.volumetric_efficiency(w, 1e5, 1e5, 10.0)) == pytest.approx(eta_n, rel=1e-12)
    ratio = (1.1e5 / 0.5e5) ** (1 / 1.4)
    assert float(gas.volumetric_efficiency(w, 0.5e5, 1.1e5, 10.0)) == pytest.approx(
        eta_n * (10 - ratio) / 9, rel=1e-12
    )
    # 4.28 corrected: eta_v V_d n / 120 p / (R T), V_d the total displacement
    assert float(gas.displaced_volume(0.085, 0.1, 4)) == pytest.approx(2.27e-3, rel=2e-3)
    mdot = float(gas.speed_density_flow(0.9, V_D, w, 1e5, 293.0))
    assert mdot == pytest.approx(0.9 * V_D * n / 120 * 1e5 / (287 * 293), rel=1e-12)
    assert float(gas.mean_piston_speed(0.1, w)) == pytest.approx(10.0)


# -- plants ---------------------------------------------------------------------------------
class QuadraticDrag(Component):
    """Torque-converter-at-stall-like load ``τ = gain·(w/k)²`` (``k`` = 21.7 rad/s per √(N·m))."""

    k = Parameter("rad/s", default=21.7, positive=True, doc="speed scale")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.gain = self.add_input("gain", "1")

    def equations(self, eq: Equations) -> None:
        w = self.flange.w
        tau = self.gain.sym * (w / self.k) ** 2
        eq.add(self.flange.tau - tau)
        eq.energy(dissipated=tau * w)


def engine_with(load: Component, **options):
    b = PlantBuilder()
    engine = b.add(MeanValueEngine("engine", **options))
    b.add(load)
    b.connect(engine.flange, load.flange)
    return b.build()


@pytest.fixture(scope="module")
def dyno():
    """Engine on a torque source (a dynamometer): trim with the speed held."""
    return engine_with(TorqueSource("load"))


@pytest.fixture(scope="module")
def drag():
    return engine_with(QuadraticDrag("conv"))


def wot_table(plant, phi: float, speeds_rpm) -> list[dict[str, float]]:
    """Steady WOT points at MBT: speed held, the load torque free."""
    held = ["engine.w", "engine.throttle", "engine.spark_advance", "engine.phi"]
    held += ["engine.egr_area", "engine.idle_integral"]
    steady = ["engine.w", "engine.p_m", "engine.T_m", "engine.x_egr", "engine.p_exh"]
    trim = TrimProblem(plant, fix=held, free=["load.tau"], steady=steady)
    p = plant.parameter_vector()
    guess = {"engine.p_m": 0.98e5, "engine.T_m": 293.0, "engine.p_exh": 1.05e5}
    guess |= {"load.tau": -150.0}
    rows = []
    for n in speeds_rpm:
        w, spark = n * RPM, 0.4
        for _ in range(3):  # MBT depends (weakly) on p_m: iterate
            fix = {"engine.w": w, "engine.throttle": 1.0, "engine.spark_advance": spark}
            fix |= {"engine.phi": phi, "engine.egr_area": 0.0, "engine.idle_integral": 0.0}
            op = trim.solve(fix, p, guess, tol=1e-6)
            spark = op["engine.spark_mbt"]
        guess = {k: op[k] for k in guess}
        torque = op["engine.torque_brake"]
        rows.append(
            {
                "rpm": n,
                "torque": torque,
                "power_kW": torque * w / 1e3,
                "bsfc": op["engine.fuel_rate"] / (torque * w) * 3.6e9,
                "bmep_bar": torque * 4 * math.pi / V_D / 1e5,
                "fmep_bar": op["engine.torque_friction"] * 4 * math.pi / V_D / 1e5,
                "eta_i_gross": op["engine.torque_indicated"] * w / (op["engine.fuel_rate"] * LHV),
                "load": -op["load.tau"],
            }
        )
    return rows


SPEEDS = range(1000, 6001, 500)


def test_wot_curve_with_power_enrichment_is_plausible(dyno):
    rows = wot_table(dyno, 1.1, SPEEDS)
    by = {r["rpm"]: r for r in rows}
    for r in rows:
        assert r["torque"] == pytest.approx(r["load"], rel=1e-9)  # steady: brake = load
    # a 2.27 L naturally aspirated SI engine: peak BMEP 9-13 bar (162-235 N*m) in the
    # mid-speed range, where the notes' volumetric efficiency peaks (3500 rpm)
    peak = max(rows, key=lambda r: r["torque"])
    assert 9.0 <= peak["bmep_bar"] <= 13.0
    assert 2500 <= peak["rpm"] <= 4500
    assert by[1500]["torque"] < peak["torque"]
    assert by[6000]["torque"] < peak["torque"]
    # rated power 40-55 kW per litre near the top of the speed range
    top = max(rows, key=lambda r: r["power_kW"])
    assert 40 <= top["power_kW"] / (V_D * 1e3) <= 55
    assert 5000 <= top["rpm"] <= 6000
    assert 1.0 <= by[3000]["fmep_bar"] <= 1.5
    stoich = {r["rpm"]: r for r in wot_table(dyno, 1.0, [2000, 2500, 3000, 3500, 4000, 4500])}
    # gross indicated efficiency at 3000 rpm, Phi = 1, MBT: the notes' 0.38-0.42
    assert 0.38 <= stoich[3000]["eta_i_gross"] <= 0.42
    # power enrichment trades efficiency for torque (Heywood Fig. 5-9): 2-6 % more torque
    assert 1.02 <= by[3000]["torque"] / stoich[3000]["torque"] <= 1.06
    # best stoichiometric BSFC: a brake efficiency of 0.30-0.39 (210-270 g/kWh)
    best = min(r["bsfc"] for r in stoich.values())
    assert 3.6e9 / (0.39 * LHV) <= best <= 3.6e9 / (0.30 * LHV)


def test_fuel_rate_is_phi_air_over_stoichiometric_afr(dyno):
    dae = dyno.dae()
    f = dae.h
    p = dyno.parameter_vector()
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = {"engine.w": rng.uniform(1000, 4500) * RPM, "engine.p_m": rng.uniform(0.2e5, 1e5)}
        x |= {"engine.T_m": rng.uniform(280, 330), "engine.x_egr": rng.uniform(0, 0.2)}
        x |= {"engine.p_exh": rng.uniform(1.0e5, 1.2e5), "engine.idle_integral": 0.0}
        phi = rng.uniform(0.8, 1.2)
        u = {"engine.throttle": 0.3, "engine.spark_advance": 0.4, "engine.phi": phi}
        u |= {"engine.egr_area": 0.0, "load.tau": 0.0}
        y = dict(
            zip(
                dae.y_names,
                np.array(
                    f([x[n] for n in dae.x_names], [], [u[n] for n in dae.u_names], p)
                ).ravel(),
                strict=True,
            )
        )
        assert y["engine.fuel_rate"] == pytest.approx(phi * y["engine.air_rate"] / 15.03, rel=1e-12)
        # the fresh air is the speed-density flow (4.28 corrected) times (1 - x_egr)
        eta_v = gas.volumetric_efficiency(x["engine.w"], x["engine.p_m"], x["engine.p_exh"], 10.0)
        mdot = gas.speed_density_flow(eta_v, V_D, x["engine.w"], x["engine.p_m"], x["engine.T_m"])
        assert y["engine.air_rate"] == pytest.approx(
            float(mdot) * (1 - x["engine.x_egr"]), rel=1e-12
        )


def test_unloaded_engine_idles_at_target(drag):
    inputs = {"engine.throttle": 0.0, "engine.spark_advance": SPARK_IDLE, "engine.phi": 1.0}
    inputs |= {"engine.egr_area": 0.0, "conv.gain": 0.0}
    res = simulate(drag, {}, inputs, 5.0, dt=0.01)
    n = res["engine.w"] / RPM
    assert abs(n[-1] - 750) <= 50
    assert np.all(np.abs(n[res.t > 4.0] - 750) <= 50)
    assert 0.15e5 < res["engine.p_m"][-1] < 0.4e5  # a throttled idle
    # the controller trims the bypass inside its range, not against a limit
    assert 0.1 < res["engine.bypass_area"][-1] / 25e-6 < 0.9
    # the nominal bypass (the controller's feedforward) lies between what the unloaded
    # engine and the engine against a converter at stall need: without the controller it
    # idles above 750 rpm alone and below it against the stalled converter, close to it
    plain = engine_with(QuadraticDrag("conv"), idle_control=False)
    op = find_operating_point(plain, {}, fix=inputs, guess={"engine.w": 80.0}, tol=1e-6)
    assert 750 < op["engine.w"] / RPM <= 1000
    stall = inputs | {"conv.gain": 1.0}
    op = find_operating_point(plain, {}, fix=stall, guess={"engine.w": 80.0}, tol=1e-6)
    assert 600 <= op["engine.w"] / RPM < 750


def test_idle_holds_against_a_converter_at_stall(drag):
    inputs = {"engine.throttle": 0.0, "engine.spark_advance": SPARK_IDLE, "engine.phi": 1.0}
    inputs |= {"engine.egr_area": 0.0, "conv.gain": ([0.0, 1.0, 1.001, 10.0], [0, 0, 1, 1])}
    res = simulate(drag, {}, inputs, 5.0, dt=0.01)
    n = res["engine.w"] / RPM
    loaded = res.t > 1.0
    assert n[loaded].min() > 600  # no stall, a moderate dip
    assert abs(n[-1] - 750) <= 50
    load = (res["engine.w"][-1] / 21.7) ** 2
    assert load == pytest.approx(12.0, rel=0.15)
    assert res["engine.torque_brake"][-1] == pytest.approx(load, rel=1e-3)


def test_wot_run_up_energy_balance_closes(dyno):
    inputs = {"engine.throttle": ([0.0, 0.1, 10.0], [0.0, 1.0, 1.0]), "engine.phi": 1.0}
    inputs |= {"engine.spark_advance": 0.45, "engine.egr_area": 0.0, "load.tau": -60.0}
    # the integrated balance is as exact as the integration: rtol 1e-8 (default) gives
    # about 1e-6, 1e-10 about 2e-8
    res = simulate(dyno, {}, inputs, 2.0, dt=0.01, options=SolverOptions(rtol=1e-10))
    w = res["engine.w"]
    assert w[-1] > 3 * w[0]
    balance = EnergyBalance.from_result(res)
    assert abs(balance.residual) < 1e-6
    # instantaneous identity on the DAE: d/dt(J w^2/2) = supplied - dissipated + w flange.tau
    dae = dyno.dae()
    col = dae.energy_names.index("engine")
    e = ca.reshape(dae.energy_component_expr, 4, len(dae.energy_names))[:, col]
    rate = ca.mtimes(ca.jacobian(e[0], dae.x), dae.ode_expr)
    flange = dae.signal_expr[dae.signal_names.index("engine.flange.tau")]
    power = flange * dae.signal_expr[dae.signal_names.index("engine.flange.w")]
    fn = ca.Function("b", [dae.x, dae.z, dae.u, dae.p], [rate, e[3] - e[2] + power, e[3]])
    p = dyno.parameter_vector()
    for i in range(0, len(res.t), 10):
        x = [res[n][i] for n in dae.x_names]
        u = [res[n][i] for n in dae.u_names]
        lhs, rhs, supplied = (float(v) for v in fn(x, [], u, p))
        assert supplied > 0
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9 * supplied)


def test_idle_linearization_is_finite_and_stable(drag):
    inputs = {"engine.throttle": 0.0, "engine.spark_advance": SPARK_IDLE, "engine.phi": 1.0}
    inputs |= {"engine.egr_area": 0.0, "conv.gain": 1.0}
    op = find_operating_point(drag, {}, fix=inputs, guess={"engine.w": 78.5}, tol=1e-6)
    assert op["engine.w"] == pytest.approx(750 * RPM, rel=1e-9)  # the integral removes offset
    model = linearize(drag, op)
    assert np.all(np.isfinite(model.A))
    assert np.all(np.isfinite(model.B))
    assert np.max(np.linalg.eigvals(model.A).real) < 0


def test_egr_dilutes_the_charge(dyno):
    fix = {"engine.w": 2000 * RPM, "engine.throttle": 0.15, "engine.spark_advance": 0.5}
    fix |= {"engine.phi": 1.0, "engine.idle_integral": 0.0}
    steady = ["engine.w", "engine.p_m", "engine.T_m", "engine.x_egr", "engine.p_exh"]
    guess = {"engine.p_m": 0.5e5, "engine.p_exh": 1.03e5, "load.tau": -50.0}
    out = {}
    for area in (0.0, 40e-6):
        op = find_operating_point(
            dyno,
            {},
            fix=fix | {"engine.egr_area": area},
            free=["load.tau"],
            steady=steady,
            guess=guess,
            tol=1e-6,
        )
        out[area] = op
    dry, wet = out[0.0], out[40e-6]
    assert dry["engine.x_egr"] == pytest.approx(0.0, abs=1e-12)
    assert 0.03 < wet["engine.x_egr"] < 0.3
    assert wet["engine.mdot_egr"] > 0
    assert wet["engine.p_m"] > dry["engine.p_m"]  # EGR fills the manifold
    assert wet["engine.T_m"] > dry["engine.T_m"]


# -- parameters -------------------------------------------------------------------------------
def test_parameter_file_round_trip(tmp_path, dyno):
    params = load_parameters(packaged_parameter_file("sedan_engine_mvem"))
    assert params.components["engine"] == "MeanValueEngine"
    names = set(MeanValueEngine.parameter_declarations())
    assert {k.split(".", 1)[1] for k in params} == names
    copy = tmp_path / "engine.toml"
    copy.write_text(params.to_toml(), encoding="utf-8")
    again = load_parameters(copy)
    assert again.to_dict() == params.to_dict()
    # the file states the calibrated defaults
    np.testing.assert_allclose(dyno.parameter_vector(params), dyno.parameter_vector(), rtol=1e-12)


@pytest.mark.parametrize(
    ("name", "value"),
    [("bore", -0.085), ("V_intake", -2.5e-3), ("V_exhaust", 0.0), ("throttle_bore", -0.06)],
)
def test_non_physical_geometry_is_rejected(dyno, name, value):
    with pytest.raises(ParameterError, match=rf"engine\.{name}"):
        dyno.parameter_vector({f"engine.{name}": value})
