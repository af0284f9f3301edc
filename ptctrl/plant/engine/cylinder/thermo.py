"""Gas properties, heat transfer and the single- and two-zone cylinder equations.

Pure CasADi expressions (``SX``/``MX`` or floats in, the same kind out); nothing here holds
state. Equation numbers are the thesis's (Chapter 4); "notes" is ``engine-model-notes.md``,
whose corrected forms are implemented.

**Charge.** Iso-octane C8H18 with air (O2 + 3.76 N2; stoichiometric AFR
``12.5·4.76·M_air/M_fuel = 15.03``, notes), equivalence ratio ``Φ`` and a mass fraction
``x_d`` of diluent (EGR or residual gas, taken as the burned products of the same ``Φ``).
Products: lean/stoichiometric ``8 CO2 + 9 H2O + 12.5(1/Φ − 1) O2 + 47/Φ N2``; rich with
CO and H2 from the water-gas equilibrium ``n_CO n_H2O/(n_CO2 n_H2) = 3.5`` (Heywood 1988,
§4.9.2). ``R_u``, ``R_b`` follow from the molar masses (4.19).

**Properties.** Unburned mixture: NASA-7 polynomials (low-temperature branch, valid
200/300–1000 K; the unburned gas stays below ~1000 K) of C8H18, O2, N2, CO2 and H2O, mass
weighted; ``γ_u`` then falls from 1.356 at 300 K to 1.29 at 700 K as the notes require
(the thesis's constant 1.35 is too high). Burned gas: ``γ_b(T)`` of eq. 4.16 with
``c_pb = γ_b R_b/(γ_b − 1)`` (4.17); its enthalpy ``h_b(T) = ∫ c_pb dT`` is integrated in
closed form (partial fractions), so ``dh_b/dT = c_pb`` holds to round-off and the energy
balance of the cycle measures only the integration error.

**Enthalpy reference.** Sensible enthalpies are zero at ``T_ref = 298.15 K``; the
unburned gas carries the releasable chemical energy ``q_c = η_c·LHV·m_fuel/m`` per kg
(``η_c = min(1, 1/Φ)``), so ``h_u − h_b`` is the absolute-enthalpy difference (including
formation) of the notes' two-zone equations, with LHV 44.3 MJ/kg (notes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias

import casadi as ca
import numpy as np

from ptctrl.units import pa_to_bar

__all__ = [
    "AFR_STOICH",
    "LHV_ISOOCTANE",
    "MOLAR_MASS",
    "NASA7_LOW",
    "R_UNIVERSAL",
    "T_REF",
    "GasMixture",
    "adiabatic_flame_temperature",
    "charge_energy",
    "gamma_burned",
    "hohenberg_coefficient",
    "mixed_temperature",
    "single_zone_pressure_rate",
    "two_zone_rates",
    "wall_heat_flow",
]

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float

#: Universal gas constant [J/(mol·K)].
R_UNIVERSAL = 8.314462618
#: Reference temperature of the sensible enthalpies [K].
T_REF = 298.15
#: Lower heating value of iso-octane (notes) [J/kg].
LHV_ISOOCTANE = 44.3e6
#: Molar masses [kg/mol].
MOLAR_MASS = {
    "C8H18": 114.2285e-3,
    "O2": 31.9988e-3,
    "N2": 28.0134e-3,
    "CO2": 44.0095e-3,
    "H2O": 18.01528e-3,
    "CO": 28.0101e-3,
    "H2": 2.01588e-3,
}
#: NASA-7 coefficients ``a1…a7`` of the low-temperature branch (upper limit 1000 K):
#: GRI-Mech 3.0 for O2, N2, CO2, H2O, CO, H2; NASA Glenn (McBride et al.) for iso-octane.
NASA7_LOW = {
    "C8H18": (
        0.815737338,
        0.0732643959,
        1.78300688e-05,
        -6.9358962e-08,
        3.21629382e-11,
        -3.04772862e04,
        24.1509994,
    ),
    "O2": (
        3.78245636,
        -0.00299673416,
        9.84730201e-06,
        -9.68129509e-09,
        3.24372837e-12,
        -1063.94356,
        3.65767573,
    ),
    "N2": (
        3.298677,
        0.0014082404,
        -3.963222e-06,
        5.641515e-09,
        -2.444854e-12,
        -1020.8999,
        3.950372,
    ),
    "CO2": (
        2.35677352,
        0.00898459677,
        -7.12356269e-06,
        2.45919022e-09,
        -1.43699548e-13,
        -48371.9697,
        9.90105222,
    ),
    "H2O": (
        4.19864056,
        -0.0020364341,
        6.52040211e-06,
        -5.48797062e-09,
        1.77197817e-12,
        -30293.7267,
        -0.849032208,
    ),
    "CO": (
        3.57953347,
        -0.00061035368,
        1.01681433e-06,
        9.07005884e-10,
        -9.04424499e-13,
        -14344.086,
        3.50840928,
    ),
    "H2": (
        2.34433112,
        0.00798052075,
        -1.9478151e-05,
        2.01572094e-08,
        -7.37611761e-12,
        -917.935173,
        0.683010238,
    ),
}
_N2_PER_O2 = 3.76
_O2_STOICH = 12.5  # mol O2 per mol C8H18
_M_AIR_PER_O2 = MOLAR_MASS["O2"] + _N2_PER_O2 * MOLAR_MASS["N2"]
#: Stoichiometric air/fuel mass ratio of iso-octane with O2 + 3.76 N2 (= 15.03, notes).
AFR_STOICH = _O2_STOICH * _M_AIR_PER_O2 / MOLAR_MASS["C8H18"]
_WATER_GAS_K = 3.5
# partial fractions of 1/(γ_b − 1) for the exact antiderivative of c_pb (see GasMixture.h_b):
# γ_b − 1 = c3 (τ − r1)(τ − r)(τ − r̄), τ = T/1000 K, one real root r1 (4.78) and a pair
_GAMMA_M1 = np.array([-0.013, 0.088, -0.214, 0.432])
_ROOTS = np.roots(_GAMMA_M1)
_R1 = float(_ROOTS[np.argmin(np.abs(_ROOTS.imag))].real)
_RC = complex(_ROOTS[np.argmax(_ROOTS.imag)])
_DQ = np.polyder(_GAMMA_M1)
_A1 = float(1 / np.polyval(_DQ, _R1))
_AC = complex(1 / np.polyval(_DQ, _RC))


def _gamma_antiderivative(tau: Num) -> Num:
    """``F(τ) = ∫ γ_b/(γ_b − 1) dτ`` of eq. 4.16 in closed form (valid for τ < 4.78)."""
    alpha, beta = _RC.real, _RC.imag
    return (
        tau
        + _A1 * ca.log(_R1 - tau)
        + _AC.real * ca.log((tau - alpha) ** 2 + beta**2)
        - 2 * _AC.imag * ca.atan2(-beta, tau - alpha)
    )


def _cp_over_r(species: str, T: Num) -> Num:
    a = NASA7_LOW[species]
    return a[0] + T * (a[1] + T * (a[2] + T * (a[3] + T * a[4])))


def _h_over_r(species: str, T: Num) -> Num:
    """``H(T)/R`` [K] of NASA-7 (absolute, including formation)."""
    a = NASA7_LOW[species]
    return T * (a[0] + T * (a[1] / 2 + T * (a[2] / 3 + T * (a[3] / 4 + T * a[4] / 5)))) + a[5]


def _sensible_h(species: str, T: Num) -> Num:
    """Sensible molar enthalpy ``h(T) − h(T_ref)`` [J/mol]."""
    return R_UNIVERSAL * (_h_over_r(species, T) - _h_over_r(species, T_REF))


def gamma_burned(T: Num) -> Num:
    """Ratio of specific heats of the burned gas, eq. 4.16 (fine near Φ = 1, notes).

    ``γ_b = −0.013 τ³ + 0.088 τ² − 0.214 τ + 1.432``, ``τ = T/1000 K``.
    """
    t = T / 1000.0
    return 1.432 + t * (-0.214 + t * (0.088 - 0.013 * t))


def _products(phi: Num) -> dict[str, Num]:
    """Moles of burned products per mole of fuel at equivalence ratio ``phi``."""
    o2 = _O2_STOICH / phi
    n2 = _N2_PER_O2 * o2
    # rich: C, H, O balances and n_CO n_H2O = K n_CO2 n_H2 give a quadratic in n_CO2
    A = 2 * o2 - 8.0  # n_CO2 + n_H2O
    K = _WATER_GAS_K
    b = 8.0 + 9.0 * K - (K - 1.0) * A
    c_rich = (-b + ca.sqrt(b**2 + 4 * (K - 1.0) * 8.0 * A)) / (2 * (K - 1.0))
    lean = phi <= 1.0
    co2 = ca.if_else(lean, 8.0, c_rich)
    h2o = ca.if_else(lean, 9.0, A - c_rich)
    return {
        "CO2": co2,
        "CO": 8.0 - co2,
        "H2O": h2o,
        "H2": 9.0 - h2o,
        "O2": ca.if_else(lean, o2 - _O2_STOICH, 0.0),
        "N2": n2,
    }


def _mass_fractions(moles: dict[str, Num]) -> dict[str, Num]:
    mass = {k: n * MOLAR_MASS[k] for k, n in moles.items()}
    total = sum(mass.values(), 0.0)
    return {k: m / total for k, m in mass.items()}


@dataclass(frozen=True)
class GasMixture:
    """Unburned charge and burned products of one cycle (symbolic in ``phi``, ``x_dil``).

    Parameters
    ----------
    phi
        Fuel/air equivalence ratio Φ [1].
    x_dil
        Mass fraction of diluent (EGR, residual) in the unburned charge [1].
    lhv
        Lower heating value of the fuel [J/kg].
    """

    phi: Num
    x_dil: Num = 0.0
    lhv: Num = LHV_ISOOCTANE

    # -- composition ---------------------------------------------------------------------
    @property
    def fuel_mass_fraction(self) -> Num:
        """Fuel mass per unit charge mass ``(1 − x_d)·Φ/(AFR_s + Φ)`` [1]."""
        return (1 - self.x_dil) * self.phi / (AFR_STOICH + self.phi)

    @property
    def air_mass_fraction(self) -> Num:
        """Fresh-air mass per unit charge mass [1]."""
        return (1 - self.x_dil) * AFR_STOICH / (AFR_STOICH + self.phi)

    @property
    def combustion_efficiency(self) -> Num:
        """``η_c = min(1, 1/Φ)``: the share of the fuel energy the oxygen can release."""
        return ca.fmin(1.0, 1.0 / self.phi)

    @property
    def q_c(self) -> Num:
        """Releasable chemical energy per kg of charge ``η_c·LHV·m_f/m`` [J/kg]."""
        return self.combustion_efficiency * self.lhv * self.fuel_mass_fraction

    def unburned_mass_fractions(self) -> dict[str, Num]:
        """Species mass fractions of the unburned charge."""
        fresh = _mass_fractions(
            {
                "C8H18": 1.0,
                "O2": _O2_STOICH / self.phi,
                "N2": _N2_PER_O2 * _O2_STOICH / self.phi,
            }
        )
        burned = self.burned_mass_fractions()
        keys = set(fresh) | set(burned)
        return {
            k: (1 - self.x_dil) * fresh.get(k, 0.0) + self.x_dil * burned.get(k, 0.0)
            for k in sorted(keys)
        }

    def burned_mass_fractions(self) -> dict[str, Num]:
        """Species mass fractions of the burned products."""
        return _mass_fractions(_products(self.phi))

    @property
    def R_u(self) -> Num:
        """Gas constant of the unburned charge [J/(kg·K)] (4.19)."""
        y = self.unburned_mass_fractions()
        return R_UNIVERSAL * sum((v / MOLAR_MASS[k] for k, v in y.items()), 0.0)

    @property
    def R_b(self) -> Num:
        """Gas constant of the burned gas [J/(kg·K)] (4.19)."""
        y = self.burned_mass_fractions()
        return R_UNIVERSAL * sum((v / MOLAR_MASS[k] for k, v in y.items()), 0.0)

    # -- unburned properties (NASA-7) ------------------------------------------------------
    def cp_u(self, T: Num) -> Num:
        """Specific heat of the unburned charge at constant pressure [J/(kg·K)]."""
        y = self.unburned_mass_fractions()
        return R_UNIVERSAL * sum((v / MOLAR_MASS[k] * _cp_over_r(k, T) for k, v in y.items()), 0.0)

    def h_u(self, T: Num) -> Num:
        """Enthalpy of the unburned charge ``q_c + h_sens(T)`` [J/kg] (see module doc)."""
        y = self.unburned_mass_fractions()
        sens = sum((v / MOLAR_MASS[k] * _sensible_h(k, T) for k, v in y.items()), 0.0)
        return self.q_c + sens

    def u_u(self, T: Num) -> Num:
        """Internal energy of the unburned charge ``h_u − R_u T`` [J/kg]."""
        return self.h_u(T) - self.R_u * T

    def gamma_u(self, T: Num) -> Num:
        """``γ_u = c_pu/(c_pu − R_u)`` [1]."""
        cp = self.cp_u(T)
        return cp / (cp - self.R_u)

    # -- burned properties (4.16, 4.17) ----------------------------------------------------
    def gamma_b(self, T: Num) -> Num:
        """``γ_b(T)`` of eq. 4.16 [1]."""
        return gamma_burned(T)

    def cp_b(self, T: Num) -> Num:
        """``c_pb = γ_b R_b/(γ_b − 1)`` [J/(kg·K)] (4.17)."""
        g = gamma_burned(T)
        return g * self.R_b / (g - 1)

    def h_b(self, T: Num) -> Num:
        """Sensible enthalpy of the burned gas ``∫_{T_ref}^{T} c_pb dT`` [J/kg].

        Closed form: ``γ_b/(γ_b − 1) = 1 + 1/(γ_b − 1)`` with the cubic of 4.16 split into
        partial fractions over its roots (one real at 4780 K, a complex pair), so
        ``dh_b/dT = c_pb`` holds to round-off (valid below 4780 K, where 4.16 reaches 1).
        """
        scale = 1000.0 * self.R_b
        return scale * (_gamma_antiderivative(T / 1000.0) - _gamma_antiderivative(T_REF / 1000.0))

    def u_b(self, T: Num) -> Num:
        """Internal energy of the burned gas ``h_b − R_b T`` [J/kg]."""
        return self.h_b(T) - self.R_b * T


# -- heat transfer (Hohenberg, 4.20 corrected) ---------------------------------------------
def hohenberg_coefficient(
    V: Num, p: Num, T: Num, mean_piston_speed: Num, c: Num = 130.0, speed_offset: Num = 1.4
) -> Num:
    """Hohenberg heat-transfer coefficient [W/(m²·K)], eq. 4.20 as corrected in the notes.

    ``h = C·V^−0.06·p^0.8·T^−0.4·(S̄_p + 1.4)^0.8`` with V in m³, **p in bar**, T in K and
    the mean piston speed in m/s (the thesis drops the +1.4; with p in Pa h is 10⁴× too
    large). ``C = 130`` in Hohenberg's correlation.

    p and T are floored at 1 Pa and 1 K: an implicit integrator's trial iterate may pass
    through a non-physical pressure, where the fractional powers would give NaN and
    stall the step control; the floor never acts on a physical state.
    """
    p_bar, T_pos = pa_to_bar(ca.fmax(p, 1.0)), ca.fmax(T, 1.0)
    return c * V**-0.06 * p_bar**0.8 * T_pos**-0.4 * (mean_piston_speed + speed_offset) ** 0.8


def wall_heat_flow(h: Num, area: Num, T: Num, T_wall: Num) -> Num:
    """Heat flow from the gas to the wall ``Q̇ = h·A·(T − T_w)`` [W] (positive = loss)."""
    return h * area * (T - T_wall)


# -- zone equations -------------------------------------------------------------------------
def single_zone_pressure_rate(
    p: Num, V: Num, dV: Num, gamma: Num, q_chem: Num = 0.0, q_loss: Num = 0.0
) -> Num:
    """Single-zone pressure rate (notes): ``ṗ = (γ − 1)/V·(Q̇_chem − Q̇_loss) − γ p V̇/V``.

    Exact for a closed ideal-gas charge with constant gas constant and ``γ(T)``: it is
    ``m c_v Ṫ = Q̇_chem − Q̇_loss − p V̇`` with ``pV = mRT``. The rates may be per unit
    time (Pa/s, m³/s, W) or per crank angle (Pa/rad, m³/rad, J/rad) consistently.
    """
    return (gamma - 1) / V * (q_chem - q_loss) - gamma * p * dV / V


def two_zone_rates(
    p: Num,
    T_u: Num,
    T_b: Num,
    m_u: Num,
    m_b: Num,
    dm_b: Num,
    dV: Num,
    q_u: Num,
    q_b: Num,
    gas: GasMixture,
) -> tuple[Num, Num, Num]:
    """Rates ``(ṗ, Ṫ_u, Ṫ_b)`` of the two-zone model (notes; 4.13–4.15 are garbled).

    ``ṗ = [−pV̇ + (R_bT_b − R_uT_u + (R_b/c_pb)(h_u − h_b))ṁ_b − (R_b/c_pb)Q̇_b
    − (R_u/c_pu)Q̇_u] / (V_b/γ_b + V_u/γ_u)``,
    ``Ṫ_u = (V_u ṗ − Q̇_u)/(m_u c_pu)`` (4.14),
    ``Ṫ_b = (V_b ṗ + (h_u − h_b)ṁ_b − Q̇_b)/(m_b c_pb)``,
    with ``V_i = m_i R_i T_i/p`` and ``Q̇_i`` the heat lost by zone i. Derived from the
    two energy balances and ``V_u + V_b = V``; rates per time or per crank angle.
    """
    R_u, R_b = gas.R_u, gas.R_b
    cp_u, cp_b = gas.cp_u(T_u), gas.cp_b(T_b)
    g_u, g_b = cp_u / (cp_u - R_u), gas.gamma_b(T_b)
    dh = gas.h_u(T_u) - gas.h_b(T_b)
    V_u = m_u * R_u * T_u / p
    V_b = m_b * R_b * T_b / p
    num = (
        -p * dV
        + (R_b * T_b - R_u * T_u + R_b / cp_b * dh) * dm_b
        - R_b / cp_b * q_b
        - R_u / cp_u * q_u
    )
    dp = num / (V_b / g_b + V_u / g_u)
    dT_u = (V_u * dp - q_u) / (m_u * cp_u)
    dT_b = (V_b * dp + dh * dm_b - q_b) / (m_b * cp_b)
    return dp, dT_u, dT_b


def adiabatic_flame_temperature(
    T_u: Num, gas: GasMixture, T_start: float = 3000.0, iterations: int = 10
) -> Num:
    """Burned temperature of unburned gas at ``T_u`` burned at constant p and enthalpy [K].

    Solves ``h_b(T_ad) = h_u(T_u)`` by Newton's method from ``T_start`` (a fixed number of
    iterations, so the result is a plain expression; ``h_b`` is increasing and convex, so
    the iterates fall monotonically onto the root from above). The notes prescribe this as
    the burned-zone temperature at spark (no dip as in the thesis's Fig. 4.21).
    """
    target = gas.h_u(T_u)
    T = T_start
    for _ in range(iterations):
        T = T - (gas.h_b(T) - target) / gas.cp_b(T)
    return T


def mixed_temperature(
    m_u: Num, T_u: Num, m_b: Num, T_b: Num, gas: GasMixture, iterations: int = 4
) -> Num:
    """Temperature of the zones mixed (and the rest burned) at constant volume and energy.

    Solves ``(m_u + m_b)·u_b(T) = m_u u_u(T_u) + m_b u_b(T_b)`` by Newton from ``T_b``:
    the step that ends the two-zone phase when ``m_u`` is a tiny remainder.
    """
    target = (m_u * gas.u_u(T_u) + m_b * gas.u_b(T_b)) / (m_u + m_b)
    T = T_b
    for _ in range(iterations):
        T = T - (gas.u_b(T) - target) / (gas.cp_b(T) - gas.R_b)
    return T


def charge_energy(m_u: Num, T_u: Num, m_b: Num, T_b: Num, gas: GasMixture) -> Num:
    """Internal energy of the charge including the releasable chemical energy [J]."""
    return m_u * gas.u_u(T_u) + m_b * gas.u_b(T_b)


# -- burned gas as a property model h(T, p), v(T, p) -------------------------------------------
class FrozenBurnedGas:
    """Burned gas of fixed composition with ``γ_b(T)`` of 4.16 (``h_p = 0``, ``v = R_bT/p``)."""

    name = "frozen"

    def __init__(self, gas: GasMixture) -> None:
        self.gas = gas

    def properties(self, T: Num, p: Num) -> tuple[Num, Num, Num, Num, Num, Num]:
        """``(h, ∂h/∂T, ∂h/∂p, v, ∂v/∂T, ∂v/∂p)`` per kg [J/kg, J/(kg·K), m³/kg, …]."""
        R = self.gas.R_b
        v = R * T / p
        return self.gas.h_b(T), self.gas.cp_b(T), 0.0 * p, v, R / p, -v / p


class EquilibriumBurnedGas:
    """Burned gas in chemical equilibrium (11 species, dissociation), from the emissions
    package's :data:`~ptctrl.plant.engine.emissions.equilibrium.equilibrium_mole_fractions`.

    ``h(T, p) = Σ X_i h̄_i(T)/M̄ − h_ref`` with NASA-7 enthalpies (including formation) and
    ``h_ref`` the enthalpy of the complete-combustion products at ``T_ref``, so that at
    low temperature it equals the sensible enthalpy of :class:`GasMixture`'s products and
    the releasable energy stays ``q_c``; dissociation shows as the extra enthalpy of CO, H2,
    OH, H, O, NO, N at high temperature (it lowers the flame temperature by ~150 K near
    2700 K). ``v = R̄T/(M̄p)``. Derivatives by automatic differentiation.
    """

    name = "equilibrium"

    def __init__(self, gas: GasMixture) -> None:
        from ptctrl.plant.engine.emissions import equilibrium as eq
        from ptctrl.plant.engine.emissions import thermo_data as td

        self.gas = gas
        T, p, phi = ca.SX.sym("T"), ca.SX.sym("p"), ca.SX.sym("phi")
        X = eq.equilibrium_mole_fractions(T, p, phi)
        species = eq.SPECIES
        mol_mass = [td.molar_mass(s) for s in species]  # kg/mol
        M = sum((X[i] * mol_mass[i] for i in range(len(species))), 0.0)
        H = sum((X[i] * R_UNIVERSAL * T * td.enthalpy_RT(s, T) for i, s in enumerate(species)), 0.0)
        ref = _products(phi)
        ref_mass = sum((n * MOLAR_MASS[k] for k, n in ref.items()), 0.0)
        h_ref = sum((n * R_UNIVERSAL * _h_over_r(k, T_REF) for k, n in ref.items()), 0.0) / ref_mass
        h = H / M - h_ref
        v = R_UNIVERSAL * T / (M * p)
        out = [h, ca.jacobian(h, T), ca.jacobian(h, p), v, ca.jacobian(v, T), ca.jacobian(v, p)]
        self._fn = ca.Function("burned_equilibrium", [T, p, phi], out)

    def properties(self, T: Num, p: Num) -> tuple[Num, Num, Num, Num, Num, Num]:
        """``(h, ∂h/∂T, ∂h/∂p, v, ∂v/∂T, ∂v/∂p)`` per kg."""
        return tuple(self._fn(T, p, self.gas.phi))


def burned_gas_model(name: str, gas: GasMixture) -> FrozenBurnedGas | EquilibriumBurnedGas:
    """``"frozen"`` (4.16) or ``"equilibrium"`` burned-gas property model for ``gas``."""
    if name == "frozen":
        return FrozenBurnedGas(gas)
    if name == "equilibrium":
        return EquilibriumBurnedGas(gas)
    raise ValueError(f"unknown burned-gas model {name!r}; use 'frozen' or 'equilibrium'")


def two_zone_rates_general(
    p: Num,
    T_u: Num,
    T_b: Num,
    m_u: Num,
    m_b: Num,
    dm_b: Num,
    dV: Num,
    q_u: Num,
    q_b: Num,
    gas: GasMixture,
    burned: FrozenBurnedGas | EquilibriumBurnedGas,
) -> tuple[Num, Num, Num]:
    """Two-zone rates ``(ṗ, Ṫ_u, Ṫ_b)`` for a burned gas with ``h(T, p)``, ``v(T, p)``.

    The same balances as :func:`two_zone_rates` — unburned
    ``m_u(c_pu Ṫ_u − v_u ṗ) = −Q̇_u``, burned
    ``m_b(h_T Ṫ_b + (h_p − v_b)ṗ) = −Q̇_b + ṁ_b(h_u − h_b)``, and
    ``V̇ = ṁ_b(v_b − v_u) + m_u(v_uT Ṫ_u + v_up ṗ) + m_b(v_bT Ṫ_b + v_bp ṗ)`` — without
    assuming a constant gas constant of the burned zone (Ferguson & Kirkpatrick's general
    form). For :class:`FrozenBurnedGas` it reduces to the notes' equations exactly.
    """
    R_u = gas.R_u
    cp_u = gas.cp_u(T_u)
    v_u = R_u * T_u / p
    vuT, vup = R_u / p, -v_u / p
    h_b, hT, hp, v_b, vbT, vbp = burned.properties(T_b, p)
    dh = gas.h_u(T_u) - h_b
    coef = vuT * v_u * m_u / cp_u + m_u * vup + vbT * (v_b - hp) * m_b / hT + m_b * vbp
    rhs = dV - dm_b * (v_b - v_u) + vuT * q_u / cp_u + vbT * (q_b - dm_b * dh) / hT
    dp = rhs / coef
    dT_u = (v_u * m_u * dp - q_u) / (m_u * cp_u)
    dT_b = ((v_b - hp) * m_b * dp - q_b + dm_b * dh) / (m_b * hT)
    return dp, dT_u, dT_b


def single_zone_rates_general(
    p: Num, T: Num, m: Num, dV: Num, q_loss: Num, burned: FrozenBurnedGas | EquilibriumBurnedGas
) -> tuple[Num, Num]:
    """``(ṗ, Ṫ)`` of a closed burned charge with ``h(T, p)``, ``v(T, p)``:
    ``m(h_T Ṫ + (h_p − v)ṗ) = −Q̇`` and ``V̇ = m(v_T Ṫ + v_p ṗ)``."""
    _, hT, hp, v, vT, vp = burned.properties(T, p)
    # Ṫ = (−Q̇/m − (h_p − v)ṗ)/h_T; V̇/m = v_T Ṫ + v_p ṗ
    dp = (dV / m + vT * q_loss / (m * hT)) / (vp - vT * (hp - v) / hT)
    dT = (-q_loss / m - (hp - v) * dp) / hT
    return dp, dT


def burned_temperature_at_enthalpy(
    h_target: Num,
    p: Num,
    burned: FrozenBurnedGas | EquilibriumBurnedGas,
    T_start: float = 3000.0,
    iterations: int = 10,
) -> Num:
    """Temperature at which the burned gas at pressure ``p`` has enthalpy ``h_target`` [K]
    (Newton from ``T_start``; for the frozen model the same as
    :func:`adiabatic_flame_temperature`)."""
    T = T_start
    for _ in range(iterations):
        h, hT, *_ = burned.properties(T, p)
        T = T - (h - h_target) / hT
    return T
