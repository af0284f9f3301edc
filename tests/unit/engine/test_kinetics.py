"""Tests of the burned-zone kinetics: Zeldovich NO (4.39) and CO (4.40), corrected forms.

The reference rates are written out here from Heywood (1988), eq. 11.8 and Table 11.1,
independently of the implementation.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.emissions import kinetics, thermo_data
from ptctrl.plant.engine.emissions.equilibrium import (
    build_equilibrium_function,
    equilibrium_composition,
    equilibrium_dict,
)
from ptctrl.plant.engine.emissions.thermo_data import SPECIES

R = 8.314462618  # J/(mol K)
IDX = {s: i for i, s in enumerate(SPECIES)}
STATE = (2600.0, 50e5, 1.0)  # T_b [K], p [Pa], Φ
V_B = 4.0e-4  # m³ (a 0.5-l cylinder near TDC-ish, large enough to be dimensionally clear)


def heywood_conc(T: float, p: float, phi: float) -> dict[str, float]:
    """Equilibrium concentrations [mol/cm³] = X p/(R T) · 1e-6."""
    x = equilibrium_dict(T, p, phi)
    return {s: v * p / (R * T) * 1e-6 for s, v in x.items()}


def heywood_no_rate(T: float, p: float, phi: float, V: float, n_no: float) -> float:
    """dN_NO/dt [mol/s] of Heywood eq. 11.8 with the Table 11.1 constants."""
    c = heywood_conc(T, p, phi)
    k1f = 7.6e13 * math.exp(-38000 / T)
    k2r = 1.5e9 * T * math.exp(-19500 / T)
    k3r = 2.0e14 * math.exp(-23650 / T)
    r1 = k1f * c["O"] * c["N2"]
    r2 = k2r * c["NO"] * c["O"]
    r3 = k3r * c["NO"] * c["H"]
    v_cm3 = V * 1e6
    a = n_no / v_cm3 / c["NO"]
    return v_cm3 * 2 * r1 * (1 - a**2) / (1 + a * r1 / (r2 + r3))


def burned_moles(T: float, p: float, V: float) -> float:
    return p * V / (R * T)


def n_no_equilibrium(T: float, p: float, phi: float, V: float) -> float:
    return equilibrium_dict(T, p, phi)["NO"] * burned_moles(T, p, V)


# -- NO -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.9, 1.5])
@pytest.mark.parametrize("state", [STATE, (2200.0, 20e5, 0.9), (2800.0, 80e5, 1.1)])
def test_no_rate_matches_heywood_11_8(state, fraction):
    n_no = fraction * n_no_equilibrium(*state, V_B)
    ours = kinetics.no_formation_rate(*state[:2], V_B, state[2], n_no)
    assert isinstance(ours, float)
    assert ours == pytest.approx(heywood_no_rate(*state, V_B, n_no), rel=1e-10)


def test_no_initial_rate_is_twice_the_forward_rate_of_reaction_1():
    T, p, phi = STATE
    c = heywood_conc(T, p, phi)
    expected = 2 * 7.6e13 * math.exp(-38000 / T) * c["O"] * c["N2"] * V_B * 1e6
    assert kinetics.no_formation_rate(T, p, V_B, phi, 0.0) == pytest.approx(expected, rel=1e-12)


def test_no_rate_sign_and_zero_at_equilibrium():
    T, p, phi = STATE
    n_e = n_no_equilibrium(T, p, phi, V_B)
    initial = kinetics.no_formation_rate(T, p, V_B, phi, 0.0)
    for f in np.linspace(0.0, 0.999, 12):
        assert kinetics.no_formation_rate(T, p, V_B, phi, f * n_e) > 0
    for f in (1.001, 1.5, 3.0):
        assert kinetics.no_formation_rate(T, p, V_B, phi, f * n_e) < 0
    assert abs(kinetics.no_formation_rate(T, p, V_B, phi, n_e)) < 1e-12 * initial


def test_no_rate_scales_with_burned_volume():
    """(1/V_b) dN_NO/dt depends on [NO] = N_NO/V_b only (corrected left side of 4.39)."""
    T, p, phi = STATE
    n_e = n_no_equilibrium(T, p, phi, V_B)
    r1 = kinetics.no_formation_rate(T, p, V_B, phi, 0.3 * n_e)
    r2 = kinetics.no_formation_rate(T, p, 2 * V_B, phi, 0.6 * n_e)
    assert r2 == pytest.approx(2 * r1, rel=1e-12)


def test_zero_burned_volume_gives_zero_rate():
    assert kinetics.no_formation_rate(2600.0, 50e5, 0.0, 1.0, 0.0) == 0.0
    assert kinetics.co_oxidation_rate(2600.0, 50e5, 0.0, 1.0, 0.0) == 0.0


def _integrate_fixed_state(T: float, p: float, phi: float, t_end: float, x0: list[float]):
    x = ca.SX.sym("x", 2)
    rates = kinetics.emission_rates(T, p, V_B, phi, x[0], x[1])
    grid = np.geomspace(1e-7, t_end, 40)
    F = ca.integrator(
        "F",
        "cvodes",
        {"x": x, "ode": ca.vertcat(*rates)},
        0.0,
        grid,
        {"abstol": 1e-16, "reltol": 1e-10},
    )
    return grid, np.asarray(F(x0=x0)["xf"])


@pytest.mark.parametrize("state", [STATE, (2400.0, 30e5, 0.9)])
def test_no_and_co_approach_equilibrium_at_fixed_state(state):
    T, p, phi = state
    n_b = burned_moles(T, p, V_B)
    x_e = equilibrium_composition(T, p, phi)
    n_no_e, n_co_e = x_e[IDX["NO"]] * n_b, x_e[IDX["CO"]] * n_b
    grid, x = _integrate_fixed_state(T, p, phi, 2.0, [0.0, 3 * n_co_e])
    assert np.all(np.diff(x[0]) >= -1e-9 * n_no_e)  # NO grows monotonically (to solver noise)
    assert x[0, -1] == pytest.approx(n_no_e, rel=1e-6)
    assert x[1, -1] == pytest.approx(n_co_e, rel=1e-8)
    # NO is not instantaneous: well below equilibrium after 10 µs
    assert x[0, np.searchsorted(grid, 1e-5)] < 0.5 * n_no_e


def test_frozen_no_and_kinetic_co_in_an_expansion():
    """Burned gas from 2750 K / 50 bar to 1350 K over 120° CA at 3000 rpm (Φ = 1).

    NO freezes at a few thousand ppm; kinetic CO ends far below measured engine-out CO
    (0.3–1 %), as the kinetics module documents.
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    t_end = (120 * math.pi / 180) / (3000 * math.pi / 30)
    T_b = 2750 - 1400 * t / t_end
    p = 50e5 * (T_b / 2750) ** (1.27 / 0.27)
    V_b = 5e-5 * (p / 50e5) ** (-1 / 1.27)  # isentropic, fixed moles
    rates = kinetics.emission_rates(T_b, p, V_b, 1.0, x[0], x[1])
    F = ca.integrator(
        "F", "cvodes", {"t": t, "x": x, "ode": ca.vertcat(*rates)}, 0.0, t_end, {"abstol": 1e-16}
    )
    n_b = burned_moles(2750.0, 50e5, 5e-5)
    x0 = [0.0, equilibrium_dict(2750.0, 50e5, 1.0)["CO"] * n_b]
    xf = np.asarray(F(x0=x0)["xf"]).ravel()
    no_ppm = kinetics.engine_out_ppm(xf[0], n_b)
    co_ppm = kinetics.engine_out_ppm(xf[1], n_b)
    end = equilibrium_dict(1350.0, float(50e5 * (1350 / 2750) ** (1.27 / 0.27)), 1.0)
    assert 1000 < no_ppm < 6000
    assert no_ppm > 100 * end["NO"] * 1e6  # frozen far above the final equilibrium
    assert end["CO"] * 1e6 < co_ppm < 1500  # frozen above equilibrium, far below 3000 ppm
    assert co_ppm == pytest.approx(650, rel=0.15)  # the figure quoted in the docstring


# -- CO -------------------------------------------------------------------------------------------
def test_co_rate_matches_4_40_with_corrected_left_side():
    T, p, phi = STATE
    c = heywood_conc(T, p, phi)
    n_co = 0.5 * c["CO"] * V_B * 1e6
    g1 = 6.76e10 * math.exp(T / 1102) * c["CO"] * c["OH"]
    g2 = 2.5e12 * math.exp(-24055 / T) * c["O2"] * c["CO"]
    expected = V_B * 1e6 * (g1 + g2) * (1 - n_co / (V_B * 1e6) / c["CO"])
    ours = kinetics.co_oxidation_rate(T, p, V_B, phi, n_co)
    assert ours > 0
    assert ours == pytest.approx(expected, rel=1e-12)
    n_e = c["CO"] * V_B * 1e6
    assert abs(kinetics.co_oxidation_rate(T, p, V_B, phi, n_e)) < 1e-12 * ours
    assert kinetics.co_oxidation_rate(T, p, V_B, phi, 2 * n_e) < 0


# -- CasADi use -------------------------------------------------------------------------------
def test_emission_rates_is_a_differentiable_sx_function():
    sym = [ca.SX.sym(n) for n in ("T", "p", "V", "phi", "n_no", "n_co")]
    out = kinetics.emission_rates(*sym)
    assert all(isinstance(o, ca.SX) for o in out)
    jac = ca.Function("J", sym, [ca.jacobian(ca.vertcat(*out), ca.vertcat(*sym))])
    j = np.asarray(jac(2600.0, 50e5, V_B, 1.0, 1e-5, 1e-4))
    assert np.isfinite(j).all()
    # d(dN_NO/dt)/dT by central differences of the numeric function
    h = 1e-3
    fd = (
        kinetics.no_formation_rate(2600.0 + h, 50e5, V_B, 1.0, 1e-5)
        - kinetics.no_formation_rate(2600.0 - h, 50e5, V_B, 1.0, 1e-5)
    ) / (2 * h)
    assert j[0, 0] == pytest.approx(fd, rel=1e-6)


def test_cheaper_equilibrium_gives_nearly_the_same_rates():
    fast = kinetics.build_emission_rates(build_equilibrium_function(n_newton=2))
    for state in [(2000.0, 20e5, 0.8), (2600.0, 50e5, 1.0), (2800.0, 80e5, 1.2)]:
        T, p, phi = state
        args = (T, p, V_B, phi, 1e-6, 1e-5)
        ref = [float(v) for v in kinetics.emission_rates(*args)]
        got = [float(v) for v in fast(*args)]
        np.testing.assert_allclose(got, ref, rtol=2e-3)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.0, 50e5, V_B, 1.0, 0.0), "T = 0 K"),
        ((2600.0, -1.0, V_B, 1.0, 0.0), "p = -1 Pa"),
        ((2600.0, 50e5, V_B, 1.8, 0.0), "phi = 1.8"),
        ((2600.0, 50e5, -1e-4, 1.0, 0.0), "V_b = -0.0001"),
        ((2600.0, 50e5, V_B, 1.0, float("nan")), "= nan mol"),
    ],
)
def test_bad_numeric_arguments_raise_parameter_error(args, match):
    with pytest.raises(ParameterError, match=match):
        kinetics.no_formation_rate(*args)
    with pytest.raises(ParameterError, match=match):
        kinetics.co_oxidation_rate(*args)


def test_rates_return_expressions_for_symbolic_arguments():
    T = ca.MX.sym("T")
    assert isinstance(kinetics.no_formation_rate(T, 50e5, V_B, 1.0, 0.0), ca.MX)
    assert isinstance(kinetics.co_oxidation_rate(T, 50e5, V_B, 1.0, 0.0), ca.MX)


# -- engine-out figures -----------------------------------------------------------------------
def test_mass_fractions_and_molar_mass():
    x = equilibrium_composition(2500.0, 40e5, 1.0)
    y = kinetics.mass_fractions(x)
    assert y.sum() == pytest.approx(1.0, abs=1e-14)
    m = kinetics.mixture_molar_mass(x)
    assert 0.0280 < m < 0.0290  # burned stoichiometric iso-octane–air, about 28.5 g/mol
    i = IDX["NO"]
    assert y[i] == pytest.approx(x[i] * thermo_data.molar_mass("NO") / m, rel=1e-13)


def test_specific_emission_uses_the_mass_fraction():
    # 3000 ppm NO in exhaust of 28.6 g/mol -> mass fraction; 0.05 kg/s exhaust at 50 kW
    y = kinetics.mass_fraction("NO", 3000e-6, 0.0286)  # 1 mol exhaust = 28.6 g
    assert y == pytest.approx(3000e-6 * 30.006 / 28.6, rel=1e-4)
    e = kinetics.specific_emission(y, 0.05, 50e3)
    assert e == pytest.approx(y * 0.05 / 50e3 * 1000 * 3.6e6, rel=1e-12)  # g/kWh
    assert 10.0 < e < 14.0


def test_engine_out_ppm():
    assert kinetics.engine_out_ppm(3e-5, 0.01) == pytest.approx(3000.0)
