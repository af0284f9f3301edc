"""Single-cylinder closed cycle: the notes' sanity figures, energy balance, bad inputs."""

import math

import casadi as ca
import numpy as np
import pytest

from ptctrl.analysis.engine_cycle import engine_cycle
from ptctrl.errors import ParameterError
from ptctrl.plant.engine.cylinder import thermo
from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel
from ptctrl.plant.engine.cylinder.conditions import (
    BlizardKeckLaw,
    CycleConditions,
    CylinderGeometry,
)


@pytest.fixture(scope="module")
def reference():
    # notes: Table 4.1 geometry, 3000 rpm, 0.5 g, phi 1, spark 30 BTDC, Wiebe 5/2/60,
    # T_IVC 330 K, T_w 473 K
    return engine_cycle()


def test_sanity_figures_of_the_notes(reference):
    r = reference
    assert 45.0 <= r.p_max_bar <= 55.0
    assert 9.0 <= r.theta_p_max_deg_atdc <= 14.0
    assert 2700.0 <= r.T_b_max_K <= 2850.0
    assert 9.5 <= r.imep_gross_bar <= 10.5
    assert 0.38 <= r.eta_ind_gross <= 0.42
    assert r.heat_loss_J / r.fuel_energy_J == pytest.approx(0.15, abs=0.025)
    assert 1150.0 <= r.T_exhaust_K <= 1300.0


def test_energy_balance_closes(reference):
    assert abs(reference.energy_balance_residual) < 5e-3
    s = reference.solution.summary
    # fuel energy = work + heat loss + change of sensible internal energy
    gas = thermo.GasMixture(1.0)
    m = 0.5e-3
    du = m * (float(gas.u_u(330.0)) - gas.q_c) - s["U_evo"]
    assert s["E_chem"] == pytest.approx(s["W"] + s["Q"] - du, rel=5e-3)
    assert s["E_fuel"] == pytest.approx(m / (1 + thermo.AFR_STOICH) * 44.3e6, rel=1e-12)


def test_work_is_the_integral_of_p_dV(reference):
    sol = reference.solution
    keep = np.concatenate([[True], np.diff(sol.theta) > 0])
    W = np.trapezoid(sol["p"][keep], sol["V"][keep])
    assert W == pytest.approx(sol.summary["W"], rel=2e-3)


@pytest.mark.parametrize(
    ("burn", "burned_gas"), [("wiebe", "frozen"), ("bk", "frozen"), ("bk", "equilibrium")]
)
def test_energy_balance_closes_for_every_model(burn, burned_gas):
    model = ClosedCycleModel(burn, burned_gas=burned_gas, rtol=1e-6, atol=1e-8)
    law = BlizardKeckLaw() if burn == "bk" else CycleConditions().burn
    sol = model.solve(CylinderGeometry(), CycleConditions(burn=law))
    assert abs(sol.summary["residual"]) < 5e-3
    assert sol.summary["x_b_evo"] > 0.999
    assert 0.36 < sol.summary["W"] / sol.summary["E_fuel"] < 0.45


def test_compression_without_heat_transfer_is_isentropic():
    # ∫ c_v dT/T = -R ln(V2/V1) along the adiabatic compression (an independent quadrature)
    model = ClosedCycleModel(burned_gas="frozen", points=(80, 40, 20))
    cond = CycleConditions(hohenberg_c=1e-9, spark_advance_deg=-10.0)
    sol = model.solve(CylinderGeometry(), cond)
    comp = sol.phase == 0
    V, p = sol["V"][comp], sol["p"][comp]
    gas = thermo.GasMixture(1.0)
    R_u = float(gas.R_u)
    T = p * V / (0.5e-3 * R_u)
    grid = np.linspace(T[0], T[-1], 4001)
    T_sym = ca.SX.sym("T")
    cp = ca.Function("cp", [T_sym], [gas.cp_u(T_sym)]).map(grid.size)
    cv = np.array(cp(grid)).ravel() - R_u
    lhs = np.trapezoid(cv / grid, grid)
    assert lhs == pytest.approx(-R_u * math.log(V[-1] / V[0]), rel=1e-6)


def test_spark_timing_moves_the_pressure_peak():
    early, late = engine_cycle(spark_deg_btdc=40.0), engine_cycle(spark_deg_btdc=10.0)
    assert early.p_max_bar > late.p_max_bar
    assert early.theta_p_max_deg_atdc < late.theta_p_max_deg_atdc


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rpm": 0.0}, "engine speed must be > 0"),
        ({"rpm": -100.0}, "engine speed must be > 0"),
        ({"trapped_mass": 0.0}, "trapped mass must be > 0"),
        ({"trapped_mass": -1e-4}, "trapped mass must be > 0"),
        ({"phi": 0.4}, r"phi must be in \[0.5, 1.6\]"),
        ({"phi": 1.7}, r"phi must be in \[0.5, 1.6\]"),
        ({"spark_deg_btdc": -180.0}, "outside the closed cycle"),
        ({"spark_deg_btdc": -179.9}, "spark after TDC beyond the cycle"),
        ({"spark_deg_btdc": 200.0}, "outside the closed cycle"),
    ],
)
def test_bad_inputs_raise_parameter_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        engine_cycle(**kwargs)


def test_bad_geometry_raises():
    with pytest.raises(ParameterError, match="compression ratio"):
        CylinderGeometry(compression_ratio=1.0)
    with pytest.raises(ParameterError, match="rod"):
        CylinderGeometry(rod=0.04)


def test_no_and_co_kinetics_freeze_in_the_expansion(reference):
    pytest.importorskip("ptctrl.plant.engine.emissions.kinetics")
    sol = reference.solution
    # notes: equilibrium-zone NO of a few thousand ppm at phi = 1, near MBT, no EGR
    assert 2000.0 < reference.no_ppm < 6000.0
    burned = sol.phase >= 1
    no, no_eq = sol["NO_ppm"][burned], sol["NO_eq_ppm"][burned]
    # NO forms below its equilibrium at the peak temperature, then freezes far above it
    i_peak = int(np.nanargmax(sol["T_b"][burned]))
    assert no[i_peak] < no_eq[i_peak]
    assert no[-1] > 20 * no_eq[-1]
    assert np.max(no) < np.max(no_eq)
    # CO relaxes quickly and freezes above its (tiny) equilibrium at EVO
    assert sol["CO_ppm"][-1] > 2 * sol["CO_eq_ppm"][-1]
    assert 50.0 < reference.co_ppm < 3000.0


def test_kinetics_pass_is_converged_in_the_grid():
    pytest.importorskip("ptctrl.plant.engine.emissions.kinetics")
    coarse = ClosedCycleModel(burned_gas="equilibrium", emissions=True, points=(20, 120, 45))
    sol = coarse.solve(CylinderGeometry(), CycleConditions())
    fine = engine_cycle()
    assert sol.summary["no_ppm"] == pytest.approx(fine.no_ppm, rel=2e-3)
    assert sol.summary["co_ppm"] == pytest.approx(fine.co_ppm, rel=2e-3)
