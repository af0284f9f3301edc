"""Kinetic NO (extended Zeldovich) and CO of the burned zone, and engine-out figures.

NO — thesis eq. 4.39 as corrected in the notes
---------------------------------------------
The extended Zeldovich mechanism (Heywood, *Internal Combustion Engine Fundamentals*,
eq. 11.8 and Table 11.1; rate constants in cm³/(mol·s), T in K)::

    O + N2  ⇌ NO + N     k1+ = 7.6e13 exp(−38000/T)
    N + O2  ⇌ NO + O     k2− = 1.5e9 T exp(−19500/T)   (the factor T is missing in 4.39)
    N + OH  ⇌ NO + H     k3− = 2.0e14 exp(−23650/T)

with N in steady state and O, OH, H, O2, N2 at their equilibrium values gives::

    (1/V_b) dN_NO/dt = 2Γ1 (1 − α²) / (1 + α Γ1/(Γ2 + Γ3)),    α = [NO]/[NO]_e

    Γ1 = k1+ [O]_e [N2]_e,   Γ2 = k2− [NO]_e [O]_e,   Γ3 = k3− [NO]_e [H]_e

with ``N_NO`` the moles of NO in the burned zone, ``[NO] = N_NO/V_b`` and the equilibrium
concentrations ``[i]_e = X_i p/(R̄ T_b)`` in mol/cm³ from
:mod:`~ptctrl.plant.engine.emissions.equilibrium` (the thesis writes mole fractions in the
Γ and ``d[NO]/dt`` on the left, which drops the dilution by the expanding burned volume;
the notes' left side ``(1/V_b) dN_NO/dt`` is used).

CO — thesis eq. 4.40 with the same correction of the left side
-------------------------------------------------------------
::

    (1/V_b) dN_CO/dt = (Γ1 + Γ2)(1 − [CO]/[CO]_e)
    Γ1 = 6.76e10 exp(+T/1102) [CO]_e [OH]_e,    Γ2 = 2.5e12 exp(−24055/T) [CO]_e [O2]_e

(Heywood §11.3; the *positive* exponent of the CO + OH rate is Heywood's fit and intended).
It is evaluated as ``(k_OH [OH]_e + k_O2 [O2]_e)([CO]_e − [CO])``, which is the same and
stays finite where ``[CO]_e`` is tiny.

.. note::
   **Kinetic CO from this model is far below measured engine-out CO.** The relaxation time
   of CO in this model is microseconds above 2000 K, so CO follows its equilibrium value
   down the expansion and freezes only around 1600–1800 K: for Φ = 1 and a burned gas
   expanding from 2750 K / 50 bar to 1350 K over 120° crank angle at 3000 rpm it ends at
   about 650 ppm (0.065 %; checked in ``tests/unit/engine/test_kinetics.py``). Measured
   engine-out CO of SI engines near stoichiometric is 0.3–1 % (3000–10000 ppm; Heywood
   §11.3; notes "Emissions"). The gap comes from what the model leaves out: radicals (H, O, OH)
   above their equilibrium levels during the expansion (three-body recombination is slow;
   Heywood §11.3), CO from crevice and wall-quench gas, and cylinder-to-cylinder and
   cycle-to-cycle Φ variation. Use the kinetic CO as a trend with Φ and load, not as an
   absolute engine-out figure; nothing here is tuned to match measurements.

Rates are stiff (CO relaxation ~1e-6 s, NO ~1e-4–1e-2 s): integrate with an implicit method
(CVODES BDF, IDAS). Everything accepts numbers or CasADi expressions (``SX``/``MX``); with
numbers only, the result is a ``float``.

Engine-out figures
------------------
Thesis 4.54/4.55 multiply a *mole percent* by the exhaust mass flow; the notes' correction
is to use the **mass fraction**: ``e_i = y_i ṁ_exh / P_brake`` (:func:`specific_emission`,
in g/kWh). :func:`engine_out_ppm` gives wet mole fractions in ppm.

Units: ``T_b`` [K], ``p`` [Pa], ``V_b`` [m³], ``N_NO``, ``N_CO`` [mol], rates [mol/s];
concentrations [mol/cm³] (Heywood's units).
"""

from __future__ import annotations

from typing import TypeAlias

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.emissions import thermo_data as td
from ptctrl.plant.engine.emissions.equilibrium import (
    concentrations,
    equilibrium_mole_fractions,
    species_index,
    validate_state,
)

__all__ = [
    "CO_RATE_CONSTANTS",
    "ZELDOVICH_RATE_CONSTANTS",
    "build_emission_rates",
    "co_oxidation_rate",
    "co_rate_from_equilibrium",
    "emission_rates",
    "engine_out_ppm",
    "mass_fraction",
    "mass_fractions",
    "mixture_molar_mass",
    "no_formation_rate",
    "no_rate_from_equilibrium",
    "specific_emission",
]

#: Heywood Table 11.1, ``k = A T^b exp(−θ/T)`` as ``(A [cm³/(mol·s)/K^b], b, θ [K])``.
ZELDOVICH_RATE_CONSTANTS = {
    "k1f": (7.6e13, 0.0, 38000.0),  # O + N2 -> NO + N
    "k2r": (1.5e9, 1.0, 19500.0),  # NO + O -> N + O2 (notes: factor T)
    "k3r": (2.0e14, 0.0, 23650.0),  # NO + H -> N + OH
}
#: CO oxidation (thesis 4.40, Heywood §11.3): ``CO + OH`` as ``(A, +1/1102 [1/K])`` —
#: ``A exp(+T/1102)`` — and ``CO + O2`` as ``(A, θ)`` — ``A exp(−θ/T)``; cm³/(mol·s).
CO_RATE_CONSTANTS = {"co_oh": (6.76e10, 1.0 / 1102.0), "co_o2": (2.5e12, 24055.0)}

#: Added to ``V_b [NO]_e`` in the ratio α so that ``V_b → 0`` stays finite [mol] (far below
#: any real amount, so the rate is exact to round-off).
_TINY_MOLES = 1e-30
#: g/kWh per kg/J.
_G_PER_KWH = 3.6e9

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float
Vector: TypeAlias = ca.SX | ca.MX | ca.DM | np.ndarray

_I = {s: species_index(s) for s in ("O", "OH", "H", "N2", "O2", "NO", "CO")}


def _arrhenius(params: tuple[float, float, float], T: Num) -> Num:
    a, b, theta = params
    return a * (T**b if b else 1.0) * ca.exp(-theta / T)


def _numeric(*args: object) -> bool:
    return all(isinstance(a, int | float | np.floating | np.integer) for a in args)


def _out(value: Num, numeric: bool) -> Num:
    return float(value) if numeric else value


def _validate(T_b: float, p: float, V_b: float, phi: float, moles: float, label: str) -> None:
    """Numeric arguments: the equilibrium's checks plus ``V_b ≥ 0`` and finite moles."""
    validate_state(T_b, p, phi)
    if not (np.isfinite(V_b) and V_b >= 0):
        raise ParameterError(f"burned-zone volume V_b = {V_b:g} m³ must be >= 0 and finite")
    if not np.isfinite(moles):
        raise ParameterError(f"{label} = {moles} mol must be finite")


def no_rate_from_equilibrium(T_b: Num, c_e: Vector, V_b: Num, N_NO: Num) -> Num:
    """``dN_NO/dt`` [mol/s] from equilibrium concentrations (eq. 4.39 corrected).

    Parameters
    ----------
    T_b
        Burned-gas temperature [K].
    c_e
        Equilibrium concentrations of the 11 species [mol/cm³] (order
        :data:`~ptctrl.plant.engine.emissions.thermo_data.SPECIES`), e.g.
        :func:`~ptctrl.plant.engine.emissions.equilibrium.concentrations` of the equilibrium.
    V_b
        Burned-zone volume [m³].
    N_NO
        Moles of NO in the burned zone [mol] (≥ 0).

    Returns
    -------
    dN_NO/dt [mol/s]: positive below equilibrium NO, zero at it, negative above.
    """
    o, n2, no, h = c_e[_I["O"]], c_e[_I["N2"]], c_e[_I["NO"]], c_e[_I["H"]]
    gamma1 = _arrhenius(ZELDOVICH_RATE_CONSTANTS["k1f"], T_b) * o * n2
    gamma2 = _arrhenius(ZELDOVICH_RATE_CONSTANTS["k2r"], T_b) * no * o
    gamma3 = _arrhenius(ZELDOVICH_RATE_CONSTANTS["k3r"], T_b) * no * h
    v_cm3 = V_b * 1e6
    alpha = N_NO / (v_cm3 * no + _TINY_MOLES)
    rate = 2 * gamma1 * (1 - alpha * alpha) / (1 + alpha * gamma1 / (gamma2 + gamma3))
    return v_cm3 * rate


def co_rate_from_equilibrium(T_b: Num, c_e: Vector, V_b: Num, N_CO: Num) -> Num:
    """``dN_CO/dt`` [mol/s] from equilibrium concentrations (eq. 4.40 corrected).

    ``(Γ1 + Γ2)(1 − [CO]/[CO]_e)·V_b`` written as
    ``(k_OH [OH]_e + k_O2 [O2]_e)(V_b [CO]_e − N_CO)``. Arguments as in
    :func:`no_rate_from_equilibrium`, ``N_CO`` the moles of CO in the burned zone.
    """
    a_oh, b_oh = CO_RATE_CONSTANTS["co_oh"]
    a_o2, th_o2 = CO_RATE_CONSTANTS["co_o2"]
    k = a_oh * ca.exp(b_oh * T_b) * c_e[_I["OH"]] + a_o2 * ca.exp(-th_o2 / T_b) * c_e[_I["O2"]]
    return k * (V_b * 1e6 * c_e[_I["CO"]] - N_CO)


def build_emission_rates(
    equilibrium: ca.Function | None = None, name: str = "emission_rates"
) -> ca.Function:
    """Function ``(T_b, p, V_b, phi, N_NO, N_CO) -> (dN_NO_dt, dN_CO_dt)`` [mol/s] (SX).

    One equilibrium solve feeds both rates. ``equilibrium`` is a Function
    ``(T, p, phi) -> X[11]``; the default is
    :data:`~ptctrl.plant.engine.emissions.equilibrium.equilibrium_mole_fractions`. Pass
    ``build_equilibrium_function(n_newton=2)`` for a cheaper, truncated solve (relative
    errors of the composition below 3e-4 over T 1000–3000 K, p 1–100 bar, Φ 0.5–1.6, i.e.
    far below the uncertainty of the rate constants; about 60 % of the default's cost).
    """
    eq = equilibrium_mole_fractions if equilibrium is None else equilibrium
    T_b, p, V_b, phi, n_no, n_co = (
        ca.SX.sym(s) for s in ("T_b", "p", "V_b", "phi", "N_NO", "N_CO")
    )
    c_e = concentrations(eq(T_b, p, phi), T_b, p)
    return ca.Function(
        name,
        [T_b, p, V_b, phi, n_no, n_co],
        [
            no_rate_from_equilibrium(T_b, c_e, V_b, n_no),
            co_rate_from_equilibrium(T_b, c_e, V_b, n_co),
        ],
        ["T_b", "p", "V_b", "phi", "N_NO", "N_CO"],
        ["dN_NO_dt", "dN_CO_dt"],
    )


#: ``emission_rates(T_b [K], p [Pa], V_b [m³], phi [1], N_NO [mol], N_CO [mol])
#: -> (dN_NO/dt, dN_CO/dt)`` [mol/s], one equilibrium solve for both (SX Function).
emission_rates: ca.Function = build_emission_rates()


def no_formation_rate(T_b: Num, p: Num, V_b: Num, phi: Num, N_NO: Num) -> Num:
    """Zeldovich ``dN_NO/dt`` [mol/s] of a burned zone (eq. 4.39 as corrected in the notes).

    Parameters
    ----------
    T_b
        Burned-gas temperature [K].
    p
        Cylinder pressure [Pa].
    V_b
        Burned-zone volume [m³].
    phi
        Fuel/air equivalence ratio of the burned gas [1].
    N_NO
        Moles of NO in the burned zone [mol].

    Returns
    -------
    float or casadi expression
        ``dN_NO/dt`` [mol/s]; a ``float`` if every argument is a number.

    Raises
    ------
    ParameterError
        With numeric arguments only: ``T_b``, ``p``, ``phi`` outside the equilibrium's
        accepted range (see :func:`~ptctrl.plant.engine.emissions.equilibrium.validate_state`),
        ``V_b < 0`` or non-finite values. Symbolic arguments are not checked; the
        Function stays finite for T 200–4000 K and converges for T 500–3500 K.
    """
    numeric = _numeric(T_b, p, V_b, phi, N_NO)
    if numeric:
        _validate(T_b, p, V_b, phi, N_NO, "N_NO")
    c_e = concentrations(equilibrium_mole_fractions(T_b, p, phi), T_b, p)
    return _out(no_rate_from_equilibrium(T_b, c_e, V_b, N_NO), numeric)


def co_oxidation_rate(T_b: Num, p: Num, V_b: Num, phi: Num, N_CO: Num) -> Num:
    """Kinetic ``dN_CO/dt`` [mol/s] of a burned zone (eq. 4.40, left side corrected).

    Arguments as in :func:`no_formation_rate`, ``N_CO`` the moles of CO [mol]. See the
    module note: the CO this predicts is far below measured engine-out CO. Raises
    :class:`~ptctrl.errors.ParameterError` as :func:`no_formation_rate` does.
    """
    numeric = _numeric(T_b, p, V_b, phi, N_CO)
    if numeric:
        _validate(T_b, p, V_b, phi, N_CO, "N_CO")
    c_e = concentrations(equilibrium_mole_fractions(T_b, p, phi), T_b, p)
    return _out(co_rate_from_equilibrium(T_b, c_e, V_b, N_CO), numeric)


# -- engine-out figures ----------------------------------------------------------------------
_MOLAR_MASS = np.array([td.molar_mass(s) for s in td.SPECIES])


def mixture_molar_mass(X: ArrayLike) -> np.ndarray:
    """Mean molar mass ``Σ X_i M_i`` [kg/mol] of compositions ``X`` (last axis: 11 species)."""
    return np.asarray(X, dtype=float) @ _MOLAR_MASS


def mass_fractions(X: ArrayLike) -> np.ndarray:
    """Mass fractions ``y_i = X_i M_i / Σ X_j M_j`` [1] of mole fractions ``X`` (last axis 11)."""
    x = np.asarray(X, dtype=float)
    m = x * _MOLAR_MASS
    return m / m.sum(axis=-1, keepdims=True)


def mass_fraction(species: str, n_species: Num, m_exhaust: Num) -> Num:
    """Mass fraction [1] of ``n_species`` moles of ``species`` in ``m_exhaust`` kg of exhaust."""
    return n_species * td.molar_mass(species) / m_exhaust


def engine_out_ppm(n_species: Num, n_exhaust: Num) -> Num:
    """Wet engine-out mole fraction in ppm: ``10⁶ · n_species / n_exhaust``.

    ``n_species`` the moles of the species leaving per cycle (e.g. the frozen ``N_NO`` at
    exhaust valve opening), ``n_exhaust`` the moles of exhaust gas in the same cycle (for
    the burned charge ``p V/(R̄ T)`` or ``m_exh / M_exh``).
    """
    return 1e6 * n_species / n_exhaust


def specific_emission(mass_fraction_value: Num, exhaust_mass_flow: Num, brake_power: Num) -> Num:
    """Brake-specific emission [g/kWh]: ``y_i ṁ_exh / P_brake`` (thesis 4.54/4.55 corrected).

    Parameters
    ----------
    mass_fraction_value
        Mass fraction ``y_i`` of the species in the exhaust [1] — not a mole percent (notes).
    exhaust_mass_flow
        Exhaust mass flow ``ṁ_exh = ṁ_air + ṁ_fuel`` [kg/s].
    brake_power
        Brake power [W] (> 0).

    Returns
    -------
    Specific emission [g/kWh].
    """
    return _G_PER_KWH * mass_fraction_value * exhaust_mass_flow / brake_power
