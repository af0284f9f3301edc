"""MultiCycleEngine as a plant component: energy identity, stroke schedule, latching."""

import itertools
import math

import casadi as ca
import numpy as np
import pytest

from ptctrl.plant import PlantBuilder
from ptctrl.plant.engine.multicycle import PHASE_MODES, MultiCycleEngine
from ptctrl.plant.library import TorqueSource
from ptctrl.sim import SolverOptions, simulate

W0 = 3000 * math.pi / 30
INPUTS = {
    "load.tau": -150.0,
    "engine.throttle": 1.0,
    "engine.spark_advance": math.radians(25),
    "engine.phi": 1.0,
    "engine.egr_area": 0.0,
}


@pytest.fixture(scope="module")
def plant():
    b = PlantBuilder()
    eng = b.add(MultiCycleEngine("engine", idle_control=False, w_start=W0))
    load = b.add(TorqueSource("load"))
    b.connect(load.flange, eng.flange)
    return b.build()


def test_interface_matches_the_mean_value_engine(plant):
    from ptctrl.plant.engine import MeanValueEngine

    mv, mc = MeanValueEngine("e"), MultiCycleEngine("e")
    assert set(mv.ports) <= set(mc.ports)  # flange, inputs and the ECU's outputs
    assert mc.ports["flange"].__class__ is mv.ports["flange"].__class__
    assert {m for m in plant.default_modes()} == {f"engine.cyl{i}" for i in (1, 2, 3, 4)}


@pytest.mark.parametrize("combo", [None, ("combustion", "expansion", "induction", "expansion")])
def test_mechanical_energy_identity(plant, combo):
    # d/dt(½ J_eff(θ) w²) = supplied − dissipated of the whole plant (Lagrange's equation)
    cyls = (1, 2, 3, 4)
    modes = (
        None if combo is None else {f"engine.cyl{i}": m for i, m in zip(cyls, combo, strict=True)}
    )
    dae = plant.dae(modes)
    p = plant.parameter_vector({})
    x0 = plant.full_state({"engine.theta": 0.3})
    xm = plant.project_state(x0, dae, p)
    u = np.array([INPUTS[n] for n in dae.u_names])
    e = dae.energy_expr
    dkin = ca.mtimes(ca.jacobian(e[0] + e[1], dae.x), dae.ode_expr)
    check = ca.Function("c", [dae.x, dae.u, dae.p], [dkin, e[3] - e[2]])
    lhs, rhs = (float(v) for v in check(xm, u, p))
    assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-6)
    assert abs(rhs) > 1.0  # not trivially zero


def test_phase_schedule_and_firing_order(plant):
    res = simulate(plant, {}, INPUTS, 0.065, dt=1e-3, options=SolverOptions(rtol=1e-5, atol=1e-7))
    starts = [(e.t, e.path) for e in res.events if e.after == "induction"]
    order = [path[-1] for _, path in starts]
    assert order[:4] == ["2", "4", "3", "1"]  # 180° apart from θ = 0: firing order 1-2-4-3
    # θ at the events, interpolated in the 1 ms samples (θ is linear in t to ~1e-5 rad)
    theta = np.interp([t for t, _ in starts[:4]], res.t, res["engine.theta"])
    np.testing.assert_allclose(theta, [math.pi, 2 * math.pi, 3 * math.pi, 4 * math.pi], atol=1e-4)
    for i in (1, 2, 3, 4):
        seq = [e.after for e in res.events if e.path == f"engine.cyl{i}"]
        for a, b in itertools.pairwise(seq):
            assert PHASE_MODES.index(b) == (PHASE_MODES.index(a) + 1) % 3
    # stroke schedule of eq. 4.49 (corrected): floor of the cycle angle over 180°
    psi = res["engine.theta"] - res["engine.cyl1_theta0"] - 2 * math.pi
    np.testing.assert_array_equal(
        res["engine.cyl1_stroke"], np.floor((psi + 2 * math.pi) / math.pi)
    )
    # spark fires (combustion starts) near 25° BTDC of each cylinder
    soc = [e.t for e in res.events if e.path == "engine.cyl1" and e.after == "combustion"]
    psi_soc = np.interp(soc, res.t, psi)
    np.testing.assert_allclose(np.degrees(psi_soc), -25 + 0.8, atol=0.2)


def test_inputs_are_latched_at_the_cycle_start(plant):
    spark = {"engine.spark_advance": (np.array([0.0, 0.012, 0.013]), np.radians([25, 25, 40]))}
    res = simulate(
        plant, {}, {**INPUTS, **spark}, 0.05, dt=1e-3, options=SolverOptions(rtol=1e-5, atol=1e-7)
    )
    latched = res["engine.cyl3_spark"]
    # cylinder 3 starts a cycle at θ = 3π (~0.03 s): before it keeps the start value, after
    # it holds the new spark although the input changed at 0.013 s
    t3 = next(e.t for e in res.events if e.path == "engine.cyl3" and e.after == "induction")
    assert latched[res.t < t3 - 1e-6] == pytest.approx(math.radians(25))
    assert latched[res.t > t3 + 1e-6] == pytest.approx(math.radians(40))
    w_cycle = res["engine.cyl3_w_cycle"][res.t > t3 + 1e-6]
    assert np.ptp(w_cycle) == 0.0  # the speed is sampled once per cycle (eq. 5.1)
