"""Tests of the 11-species burned-gas equilibrium (thesis 4.35–4.38, corrected 4.37).

Independent references: JANAF standard enthalpies/entropies, the Olikara–Borman
equilibrium-constant fits as tabulated by Ferguson, and Cantera's equilibrium solver
(GRI-3.0 species restricted to the same eleven) as a test dependency.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.emissions import equilibrium, thermo_data
from ptctrl.plant.engine.emissions.equilibrium import (
    build_equilibrium_function,
    equilibrium_composition,
    equilibrium_constants,
    equilibrium_details,
    equilibrium_dict,
    equilibrium_mole_fractions,
    equilibrium_mole_fractions_implicit,
)
from ptctrl.plant.engine.emissions.thermo_data import SPECIES

P_ATM = 101325.0
R = 8.314462618
IDX = {s: i for i, s in enumerate(SPECIES)}

# JANAF Thermochemical Tables (4th ed., 1998): ΔfH°(298.15 K) [kJ/mol], S°(298.15 K) [J/(mol K)]
JANAF = {
    "CO2": (-393.52, 213.79),
    "H2O": (-241.83, 188.83),
    "N2": (0.0, 191.61),
    "O2": (0.0, 205.15),
    "CO": (-110.53, 197.66),
    "H2": (0.0, 130.68),
    "H": (218.00, 114.72),
    "O": (249.18, 161.06),
    "OH": (38.99, 183.74),
    "NO": (90.29, 210.76),
    "N": (472.68, 153.30),
}

# Olikara & Borman (SAE 750468) fits as tabulated by Ferguson (Internal Combustion Engines,
# Table of log10 Kp = A ln(T/1000) + B/T + C + D T + E T², p0 = 1 atm), fitted to JANAF.
OLIKARA_BORMAN = {
    "0.5H2=H": (0.432168, -0.112464e5, 0.267269e1, -0.745744e-4, 0.242484e-8),
    "0.5O2=O": (0.310805, -0.129540e5, 0.321779e1, -0.738336e-4, 0.344645e-8),
    "0.5H2+0.5O2=OH": (-0.141784, -0.213308e4, 0.853461, 0.355015e-4, -0.310227e-8),
    "0.5O2+0.5N2=NO": (0.150879e-1, -0.470959e4, 0.646096, 0.272805e-5, -0.154444e-8),
    "H2+0.5O2=H2O": (-0.752364, 0.124210e5, -0.260286e1, 0.259556e-3, -0.162687e-7),
    "CO+0.5O2=CO2": (-0.415302e-2, 0.148627e5, -0.475746e1, 0.124699e-3, -0.900227e-8),
}

# atoms per species (C, H, O, N), written out independently of thermo_data
ATOMS = {
    "CO2": (1, 0, 2, 0),
    "H2O": (0, 2, 1, 0),
    "N2": (0, 0, 0, 2),
    "O2": (0, 0, 2, 0),
    "CO": (1, 0, 1, 0),
    "H2": (0, 2, 0, 0),
    "H": (0, 1, 0, 0),
    "O": (0, 0, 1, 0),
    "OH": (0, 1, 1, 0),
    "NO": (0, 0, 1, 1),
    "N": (0, 0, 0, 1),
}
A = np.array([ATOMS[s] for s in SPECIES], dtype=float)

# Cantera comparison grid: T 1800–2800 K, p 10–80 bar, Φ 0.8–1.2 (125 points)
GRID_T = (1800.0, 2050.0, 2300.0, 2550.0, 2800.0)
GRID_P_BAR = (10.0, 25.0, 40.0, 60.0, 80.0)
GRID_PHI = (0.8, 0.9, 1.0, 1.1, 1.2)
MAJOR = ("CO2", "H2O", "N2", "O2")
MINOR = ("NO", "OH", "CO", "H2", "O", "H")


def atoms_per_mole_fuel(phi: float) -> np.ndarray:
    """C, H, O, N atoms per mole of C8H18 in C8H18 + (12.5/Φ)(O2 + 3.76 N2)."""
    return np.array([8.0, 18.0, 25.0 / phi, 2 * 3.76 * 12.5 / phi])


def grid(t, p, phi):
    tt, pp, ff = np.meshgrid(t, p, phi, indexing="ij")
    return tt.ravel(), pp.ravel(), ff.ravel()


def relation_residuals(x: np.ndarray, T: float, p: float) -> np.ndarray:
    """ln of (lhs/rhs) of the seven corrected relations 4.37 at one state."""
    lnk = np.array([float(v) for v in equilibrium_constants(float(T))])
    lp = math.log(p / P_ATM)
    lx = {s: math.log(x[IDX[s]]) for s in SPECIES}
    return np.array(
        [
            lx["H"] - 0.5 * (lnk[0] - lp) - 0.5 * lx["H2"],
            lx["O"] - 0.5 * (lnk[1] - lp) - 0.5 * lx["O2"],
            lx["N"] - 0.5 * (lnk[2] - lp) - 0.5 * lx["N2"],
            lx["H2"] - (lnk[3] - 0.5 * lp) - lx["H2O"] + 0.5 * lx["O2"],
            lx["OH"] - (lnk[4] - 0.5 * lp) - lx["H2O"] + 0.5 * lx["H2"],
            lx["CO"] - (lnk[5] - 0.5 * lp) - lx["CO2"] + 0.5 * lx["O2"],
            lx["NO"] - lnk[6] - 0.5 * (lx["N2"] + lx["O2"]),
        ]
    )


# -- thermodynamic data ----------------------------------------------------------------------
@pytest.mark.parametrize("species", SPECIES)
def test_standard_enthalpy_and_entropy_match_janaf(species):
    h = float(thermo_data.enthalpy_RT(species, 298.15)) * R * 298.15 / 1000
    s = float(thermo_data.entropy_R(species, 298.15)) * R
    h_ref, s_ref = JANAF[species]
    # GRI-3.0 takes the newer ΔfH(NO) = 91.26 kJ/mol (ATcT ~91.1) against JANAF's 90.29
    assert h == pytest.approx(h_ref, abs=1.2 if species == "NO" else 0.5)
    assert s == pytest.approx(s_ref, abs=0.1)


def test_gibbs_energy_is_enthalpy_minus_entropy():
    for species in SPECIES:
        for T in (500.0, 999.0, 1000.0, 1800.0, 3000.0):
            g = float(thermo_data.gibbs_RT(species, T))
            h, s = (
                float(thermo_data.enthalpy_RT(species, T)),
                float(thermo_data.entropy_R(species, T)),
            )
            assert g == pytest.approx(h - s, rel=1e-13, abs=1e-12)


def test_polynomial_sets_join_at_t_mid():
    for species in SPECIES:
        lo = thermo_data.THERMO[species].low
        hi = thermo_data.THERMO[species].high
        for fun in (thermo_data.cp_R, thermo_data.enthalpy_RT, thermo_data.entropy_R):
            below, above = float(fun(species, 1000.0 - 1e-9)), float(fun(species, 1000.0))
            assert below == pytest.approx(above, rel=2e-3, abs=2e-3), (species, fun.__name__)
        assert len(lo) == len(hi) == 7


def test_molar_masses():
    assert thermo_data.molar_mass("CO2") == pytest.approx(44.0095e-3, rel=1e-4)
    assert thermo_data.molar_mass("H2O") == pytest.approx(18.0153e-3, rel=1e-4)
    assert thermo_data.molar_mass("N2") == pytest.approx(28.0134e-3, rel=1e-4)


def test_coefficients_are_those_of_gri30():
    ct = pytest.importorskip("cantera")
    gas = ct.Solution("gri30.yaml")
    for species, data in thermo_data.THERMO.items():
        c = gas.species(species).thermo.coeffs
        assert c[0] == data.t_mid
        np.testing.assert_allclose(c[1:8], data.high, rtol=1e-12, err_msg=species)
        np.testing.assert_allclose(c[8:15], data.low, rtol=1e-12, err_msg=species)


@pytest.mark.parametrize("reaction", sorted(OLIKARA_BORMAN))
def test_equilibrium_constants_match_olikara_borman(reaction):
    a, b, c, d, e = OLIKARA_BORMAN[reaction]
    # NO: shift by GRI's ΔfH(NO) − JANAF's (the fit is JANAF-based): ΔΔH/(ln10 R T)
    h_no = float(thermo_data.enthalpy_RT("NO", 298.15)) * R * 298.15
    dh_no = h_no - JANAF["NO"][0] * 1000
    for T in np.linspace(1000.0, 3000.0, 21):
        lk = [float(v) for v in equilibrium_constants(float(T))]
        ours = {
            "0.5H2=H": 0.5 * lk[0],
            "0.5O2=O": 0.5 * lk[1],
            "0.5H2+0.5O2=OH": lk[4] - lk[3],
            "0.5O2+0.5N2=NO": lk[6] + dh_no / (R * T),
            "H2+0.5O2=H2O": -lk[3],
            "CO+0.5O2=CO2": -lk[5],
        }[reaction] / math.log(10)
        fit = a * math.log(T / 1000) + b / T + c + d * T + e * T**2
        assert ours == pytest.approx(fit, abs=0.01), (reaction, T)


# -- the solve --------------------------------------------------------------------------------
def test_elements_are_conserved():
    t, p, phi = grid(
        np.linspace(1000, 3000, 9), np.geomspace(1e5, 100e5, 5), np.linspace(0.5, 1.6, 12)
    )
    x, n = equilibrium_details(t, p, phi)
    chi = x * n[:, None]
    for k in range(t.size):
        b = atoms_per_mole_fuel(phi[k])
        np.testing.assert_allclose(chi[k] @ A, b, rtol=1e-10, atol=0)
        assert x[k].sum() == pytest.approx(1.0, abs=1e-13)


def test_corrected_equilibrium_relations_hold():
    """All seven relations of 4.37 with the (p/p0)^½ factors of the notes, to round-off."""
    for T, p, phi in [
        (1200.0, 2e5, 0.6),
        (2000.0, 20e5, 1.0),
        (2700.0, 60e5, 1.3),
        (3000.0, 1e5, 1.6),
    ]:
        x = equilibrium_composition(T, p, phi)
        np.testing.assert_allclose(relation_residuals(x, T, p), 0, atol=1e-11)


def test_converges_to_round_off_over_the_range_of_use_and_beyond():
    T, p, phi = ca.SX.sym("T"), ca.SX.sym("p"), ca.SX.sym("phi")
    x = equilibrium_mole_fractions(T, p, phi)
    # residual of 4.37 (log form, from X alone) and of ΣX = 1
    lnk = equilibrium_constants(T)
    lp = ca.log(p / P_ATM)
    lx = [ca.log(x[i]) for i in range(11)]
    rel = ca.vertcat(
        lx[IDX["H"]] - 0.5 * (lnk[0] - lp) - 0.5 * lx[IDX["H2"]],
        lx[IDX["CO"]] - (lnk[5] - 0.5 * lp) - lx[IDX["CO2"]] + 0.5 * lx[IDX["O2"]],
        lx[IDX["NO"]] - lnk[6] - 0.5 * (lx[IDX["N2"]] + lx[IDX["O2"]]),
        ca.sum1(x) - 1,
    )
    b_o = 25.0 / phi
    o_atoms = ca.mtimes(ca.DM(A[:, 2]).T, x)
    c_atoms = ca.mtimes(ca.DM(A[:, 0]).T, x)
    # O/C ratio of the products equals that of the mixture
    ratio = o_atoms / c_atoms / (b_o / 8.0) - 1
    check = ca.Function("check", [T, p, phi], [ca.vertcat(rel, ratio)])
    for t_range, p_range, phi_range in [
        ((1000, 3000), (1e5, 100e5), (0.5, 1.6)),
        ((500, 3500), (0.1e5, 200e5), (0.4, 1.8)),
    ]:
        t, pp, ff = grid(
            np.linspace(*t_range, 41), np.geomspace(*p_range, 9), np.linspace(*phi_range, 23)
        )
        r = np.abs(np.asarray(check.map(t.size)(t, pp, ff)))
        assert np.isfinite(r).all()
        assert r.max() < 1e-11, (t_range, r.max())


def test_function_stays_finite_and_normalised_far_outside_the_range():
    t, p, phi = grid(np.linspace(200, 4000, 39), np.geomspace(0.1e5, 200e5, 7), (0.4, 1.0, 1.8))
    x = np.asarray(equilibrium_mole_fractions.map(t.size)(t, p, phi))
    assert np.isfinite(x).all()
    assert (x > 0).all()
    np.testing.assert_allclose(x.sum(axis=0), 1.0, atol=1e-12)


def test_numpy_wrapper_converges_down_to_300_K():
    t, p, phi = grid(
        np.linspace(300, 1000, 15), np.geomspace(0.1e5, 200e5, 7), np.linspace(0.5, 1.6, 12)
    )
    x, _n = equilibrium_details(t, p, phi)  # raises EquilibriumError if a residual > 1e-9
    assert np.isfinite(x).all()
    assert (x > 0).all()


def test_complete_combustion_limit_at_low_temperature():
    """At 1000 K and lean, the products are CO2, H2O, N2 and the excess O2 (Φ = 0.8).

    (Equilibrium NO, ~1e2 ppm at 1000 K, takes its oxygen from the excess O2.)
    """
    phi = 0.8
    x = equilibrium_composition(1000.0, 10e5, phi)
    moles = {"CO2": 8.0, "H2O": 9.0, "N2": 3.76 * 12.5 / phi, "O2": 12.5 / phi - 12.5}
    total = sum(moles.values())
    for s, m in moles.items():
        assert x[IDX[s]] == pytest.approx(m / total, rel=1e-5 if s in ("CO2", "H2O") else 1e-3)


def test_pressure_suppresses_dissociation():
    lo, hi = equilibrium_dict(2600.0, 10e5, 1.0), equilibrium_dict(2600.0, 80e5, 1.0)
    for s in ("CO", "H2", "O", "H", "OH", "N"):
        assert hi[s] < lo[s]
    assert hi["CO2"] > lo["CO2"]


@pytest.mark.parametrize("T", [2600.0, 2700.0, 2800.0])
def test_equilibrium_no_is_a_few_thousand_ppm_at_stoichiometric(T):
    for p in (30e5, 50e5):
        ppm = equilibrium_dict(T, p, 1.0)["NO"] * 1e6
        assert 2000.0 < ppm < 10000.0


def test_agrees_with_cantera():
    ct = pytest.importorskip("cantera")
    gri = ct.Solution("gri30.yaml")
    gas = ct.Solution(thermo="ideal-gas", species=[gri.species(s) for s in SPECIES])
    worst = dict.fromkeys(SPECIES, 0.0)
    n_points = 0
    for T in GRID_T:
        for p_bar in GRID_P_BAR:
            for phi in GRID_PHI:
                # same atoms as C8H18 + (12.5/Φ)(O2 + 3.76 N2), written with these species
                gas.TPX = T, p_bar * 1e5, {"CO": 8, "H2": 9, "O2": 12.5 / phi - 4, "N2": 47 / phi}
                gas.equilibrate("TP")
                ref = {s: gas.X[gas.species_index(s)] for s in SPECIES}
                ours = equilibrium_dict(T, p_bar * 1e5, phi)
                for s in MAJOR:
                    if ref[s] > 1e-3:
                        assert ours[s] == pytest.approx(ref[s], rel=0.02), (s, T, p_bar, phi)
                for s in MINOR:
                    assert ours[s] == pytest.approx(ref[s], rel=0.10), (s, T, p_bar, phi)
                for s in SPECIES:
                    worst[s] = max(worst[s], abs(ours[s] / ref[s] - 1))
                n_points += 1
    assert n_points >= 27
    # same thermodynamic data: the two solvers agree far inside the tolerances
    assert max(worst.values()) < 1e-6, worst


def test_agrees_with_cantera_vcs_over_the_whole_range_of_use():
    """T 1000–3000 K, p 1–100 bar, Φ 0.5–1.6 against Cantera's VCS solver.

    (Cantera's default element-potential solver conserves O only to ~1e-10, which near
    Φ = 1 at 1000 K shifts the ~1e-8 O2 level by 1e-3; VCS conserves elements exactly.)
    """
    ct = pytest.importorskip("cantera")
    gri = ct.Solution("gri30.yaml")
    gas = ct.Solution(thermo="ideal-gas", species=[gri.species(s) for s in SPECIES])
    t, p, phi = grid(np.linspace(1000.5, 3000, 9), (1e5, 10e5, 100e5), np.linspace(0.5, 1.6, 12))
    ours = equilibrium_composition(t, p, phi)
    for k in range(t.size):
        gas.TPX = t[k], p[k], {"CO": 8, "H2": 9, "O2": 12.5 / phi[k] - 4, "N2": 47 / phi[k]}
        gas.equilibrate("TP", solver="vcs")
        ref = np.array([gas.X[gas.species_index(s)] for s in SPECIES])
        np.testing.assert_allclose(ours[k], ref, rtol=1e-5, err_msg=str((t[k], p[k], phi[k])))


# -- differentiability and CasADi use ------------------------------------------------------------
def _jacobian(fun: ca.Function) -> ca.Function:
    T, p, phi = ca.MX.sym("T"), ca.MX.sym("p"), ca.MX.sym("phi")
    th = ca.vertcat(T, p, phi)
    return ca.Function("J", [T, p, phi], [ca.jacobian(fun(T, p, phi), th)])


@pytest.mark.parametrize(
    "state", [(2500.0, 50e5, 1.0), (1800.0, 10e5, 0.8), (2800.0, 80e5, 1.2), (1200.0, 2e5, 1.5)]
)
def test_derivatives_match_implicit_function_node_and_finite_differences(state):
    implicit = equilibrium_mole_fractions_implicit()
    x_sx = np.asarray(equilibrium_mole_fractions(*state)).ravel()
    x_rf = np.asarray(implicit(*state)).ravel()
    np.testing.assert_allclose(x_sx, x_rf, rtol=1e-12)
    j_sx = np.asarray(_jacobian(equilibrium_mole_fractions)(*state))
    j_rf = np.asarray(_jacobian(implicit)(*state))
    scale = np.abs(x_sx)[:, None] / np.array(state)[None, :]  # dX ~ X/θ
    np.testing.assert_allclose(j_sx / scale, j_rf / scale, atol=1e-8)
    # central differences (relative steps) of the numpy wrapper
    for k in range(3):
        h = 1e-6 * state[k]
        up, dn = list(state), list(state)
        up[k] += h
        dn[k] -= h
        fd = (equilibrium_composition(*up) - equilibrium_composition(*dn)) / (2 * h)
        np.testing.assert_allclose(j_sx[:, k] / scale[:, k], fd / scale[:, k], atol=1e-6)


def test_phi_derivative_is_continuous_through_stoichiometric():
    j = _jacobian(equilibrium_mole_fractions)
    at = np.asarray(j(2400.0, 40e5, 1.0))[:, 2]
    for side in (1 - 1e-7, 1 + 1e-7):
        near = np.asarray(j(2400.0, 40e5, side))[:, 2]
        np.testing.assert_allclose(near, at, rtol=1e-4, atol=1e-12)


def test_callable_on_sx_and_mx_and_fewer_newton_steps_are_close():
    T = ca.SX.sym("T")
    expr = equilibrium_mole_fractions(T, 40e5, 1.0)
    assert isinstance(expr, ca.SX)
    Tm = ca.MX.sym("T")
    assert isinstance(equilibrium_mole_fractions(Tm, 40e5, 1.0), ca.MX)
    t, p, phi = grid(
        np.linspace(1800, 3000, 13), np.geomspace(5e5, 100e5, 5), np.linspace(0.5, 1.6, 12)
    )
    ref = np.asarray(equilibrium_mole_fractions.map(t.size)(t, p, phi))
    for n_newton, tol in ((2, 1e-3), (3, 1e-6)):
        fast = build_equilibrium_function(n_newton=n_newton)
        x = np.asarray(fast.map(t.size)(t, p, phi))
        assert np.abs(x / ref - 1).max() < tol


# -- numpy wrapper and errors -----------------------------------------------------------------
def test_numpy_wrapper_broadcasts():
    x = equilibrium_composition([2000.0, 2500.0], 50e5, [[0.9], [1.1]])
    assert x.shape == (2, 2, 11)
    np.testing.assert_allclose(x[1, 0], equilibrium_composition(2000.0, 50e5, 1.1), rtol=1e-14)
    assert list(equilibrium_dict(2000.0, 50e5, 1.0)) == list(SPECIES)


@pytest.mark.parametrize(
    ("T", "p", "phi", "match"),
    [
        (0.0, 50e5, 1.0, "T = 0 K"),
        (-300.0, 50e5, 1.0, "T = -300 K"),
        (5000.0, 50e5, 1.0, "T = 5000 K"),
        (2000.0, 0.0, 1.0, "p = 0 Pa"),
        (2000.0, -1e5, 1.0, "p = -100000 Pa"),
        (2000.0, 50e5, 0.3, "phi = 0.3"),
        (2000.0, 50e5, 1.7, "phi = 1.7"),
        (2000.0, 50e5, float("nan"), "phi = nan"),
        ([2000.0, -1.0], 50e5, 1.0, "T = -1 K"),
    ],
)
def test_bad_inputs_raise_parameter_error_naming_the_value(T, p, phi, match):
    with pytest.raises(ParameterError, match=match):
        equilibrium_composition(T, p, phi)


def test_builder_rejects_zero_newton_steps():
    with pytest.raises(ParameterError, match="n_newton"):
        build_equilibrium_function(n_newton=0)


def test_module_constants():
    assert equilibrium.PHI_RANGE == (0.5, 1.6)
    assert SPECIES == ("CO2", "H2O", "N2", "O2", "CO", "H2", "H", "O", "OH", "NO", "N")
