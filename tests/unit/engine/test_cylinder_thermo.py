"""Gas properties and zone equations: independent checks (Cantera, closed forms, AD vs FD)."""

import math

import casadi as ca
import numpy as np
import pytest

from ptctrl.plant.engine.cylinder import thermo as th

ct = pytest.importorskip("cantera")


def test_stoichiometric_afr_and_gas_constants():
    assert th.AFR_STOICH == pytest.approx(15.03, abs=0.005)  # notes: 15.03, not 14.6
    gas = th.GasMixture(1.0)
    # unburned: 1 C8H18 + 12.5 (O2 + 3.76 N2) = 60.5 mol of 1830.9 g
    assert gas.R_u == pytest.approx(th.R_UNIVERSAL * 60.5 / 1.83086, rel=1e-4)
    # burned: 8 CO2 + 9 H2O + 47 N2 = 64 mol of the same mass
    assert float(gas.R_b) == pytest.approx(th.R_UNIVERSAL * 64 / 1.83086, rel=1e-4)
    assert float(gas.q_c) == pytest.approx(44.3e6 / (1 + th.AFR_STOICH), rel=1e-12)


def test_unburned_gamma_falls_as_the_notes_say():
    gas = th.GasMixture(1.0)
    assert float(gas.gamma_u(300.0)) == pytest.approx(1.354, abs=0.003)
    assert float(gas.gamma_u(700.0)) == pytest.approx(1.29, abs=0.004)


def test_unburned_cp_matches_cantera_for_the_air_part():
    gas = th.GasMixture(0.5, x_dil=0.0)
    y = gas.unburned_mass_fractions()
    g = ct.Solution("gri30.yaml")
    for T in (300.0, 600.0, 900.0):
        g.TPY = T, 1e5, {"O2": float(y["O2"]), "N2": float(y["N2"])}
        cp_air = g.cp_mass * (float(y["O2"]) + float(y["N2"]))
        cp_fuel = float(y["C8H18"]) * th.R_UNIVERSAL / th.MOLAR_MASS["C8H18"]
        cp_fuel *= th._cp_over_r("C8H18", T)
        assert float(gas.cp_u(T)) == pytest.approx(cp_air + cp_fuel, rel=1e-4)


def test_burned_enthalpy_is_the_integral_of_cp_and_gamma_is_4_16():
    gas = th.GasMixture(1.0)
    T = ca.SX.sym("T")
    dh = ca.Function("dh", [T], [ca.jacobian(gas.h_b(T), T)])
    for t in (400.0, 1500.0, 2800.0):
        assert float(dh(t)) == pytest.approx(float(gas.cp_b(t)), rel=1e-13)
        tau = t / 1000
        g416 = -0.013 * tau**3 + 0.088 * tau**2 - 0.214 * tau + 1.432
        assert float(gas.gamma_b(t)) == pytest.approx(g416, rel=1e-14)
    assert float(gas.h_b(th.T_REF)) == pytest.approx(0.0, abs=1e-9)
    # and h_b is the integral of c_pb (trapezoid on a fine grid)
    grid = np.linspace(th.T_REF, 2500.0, 20001)
    cp = np.array(ca.Function("cp", [T], [gas.cp_b(T)]).map(grid.size)(grid)).ravel()
    assert float(gas.h_b(2500.0)) == pytest.approx(np.trapezoid(cp, grid), rel=1e-8)


def test_general_two_zone_form_reduces_to_the_notes_equations():
    gas = th.GasMixture(1.0)
    args = (40e5, 800.0, 2700.0, 0.3e-3, 0.2e-3, 0.01, 1e-5, 5.0, 10.0, gas)
    a = np.array([float(v) for v in th.two_zone_rates(*args)])
    b = np.array([float(v) for v in th.two_zone_rates_general(*args, th.FrozenBurnedGas(gas))])
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_two_zone_rates_conserve_energy_and_volume():
    # U = m_u u_u + m_b u_b changes by -p dV - Q (first law), V_u + V_b = V is kept
    gas = th.GasMixture(1.0)
    p, T_u, T_b, m_u, m_b, dm_b, dV, q_u, q_b = 40e5, 800.0, 2700.0, 3e-4, 2e-4, 0.01, 1e-5, 5, 10
    dp, dT_u, dT_b = (
        float(v) for v in th.two_zone_rates(p, T_u, T_b, m_u, m_b, dm_b, dV, q_u, q_b, gas)
    )
    cv_u = float(gas.cp_u(T_u)) - gas.R_u
    cv_b = float(gas.cp_b(T_b)) - float(gas.R_b)
    dU = (
        -dm_b * float(gas.u_u(T_u))
        + m_u * cv_u * dT_u
        + dm_b * float(gas.u_b(T_b))
        + m_b * cv_b * dT_b
    )
    assert dU == pytest.approx(-p * dV - q_u - q_b, rel=1e-9)
    R_u, R_b = gas.R_u, float(gas.R_b)
    dVol = (-dm_b * R_u * T_u + m_u * R_u * dT_u + dm_b * R_b * T_b + m_b * R_b * dT_b) / p
    dVol -= (m_u * R_u * T_u + m_b * R_b * T_b) * dp / p**2
    assert dVol == pytest.approx(dV, rel=1e-9)


def test_equilibrium_burned_gas_matches_cantera():
    gas = th.GasMixture(1.0)
    eq = th.EquilibriumBurnedGas(gas)
    g = ct.Solution("gri30.yaml")
    g.TPX = th.T_REF, 1e5, {"CO2": 8, "H2O": 9, "N2": 47}
    h0 = g.enthalpy_mass
    for T, p in ((1500.0, 40e5), (2600.0, 60e5), (2900.0, 20e5)):
        g.TPX = T, p, {"CO2": 8, "H2O": 9, "N2": 47}
        g.equilibrate("TP")
        h, _, _, v, _, _ = (float(x) for x in eq.properties(T, p))
        assert h == pytest.approx(g.enthalpy_mass - h0, rel=2e-4)
        assert v == pytest.approx(g.v, rel=1e-5)


def test_flame_temperatures_frozen_and_equilibrium():
    gas = th.GasMixture(1.0)
    frozen = float(th.adiabatic_flame_temperature(700.0, gas))
    assert float(gas.h_b(frozen)) == pytest.approx(float(gas.h_u(700.0)), rel=1e-10)
    eq = float(
        th.burned_temperature_at_enthalpy(gas.h_u(700.0), 20e5, th.EquilibriumBurnedGas(gas))
    )
    # dissociation lowers the flame temperature by ~140 K (Cantera HP equilibrium: 2546 K)
    assert 2520 < eq < 2570
    assert frozen - eq == pytest.approx(140, abs=30)


def test_single_zone_rate_is_isentropic_without_heat():
    p, V, dV, gamma = 20e5, 1e-4, -2e-6, 1.33
    assert float(th.single_zone_pressure_rate(p, V, dV, gamma)) == pytest.approx(
        -gamma * p * dV / V
    )


def test_hohenberg_units():
    # h = 130 V^-0.06 (p/bar)^0.8 T^-0.4 (Sp + 1.4)^0.8
    h = float(th.hohenberg_coefficient(1e-4, 50e5, 2500.0, 10.0))
    assert h == pytest.approx(130 * 1e-4**-0.06 * 50**0.8 * 2500**-0.4 * 11.4**0.8, rel=1e-12)
    assert 1000 < h < 3000  # W/(m² K): a realistic peak, not 10⁴ times too large
    assert math.isfinite(h)
