"""Eleven-species chemical equilibrium of iso-octane–air products (thesis §4.1.4).

The burned gas of ``C8H18 + (12.5/Φ)(O2 + 3.76 N2)`` is taken to be the ideal-gas mixture of
``CO2, H2O, N2, O2, CO, H2, H, O, OH, NO, N`` (:data:`SPECIES`) in chemical equilibrium at
the temperature ``T`` and pressure ``p``.

Equations
---------
With ``χ_i`` the moles of species ``i`` per mole of fuel, ``n = Σχ_i`` and ``X_i = χ_i/n``
(thesis eq. 4.36, correct as printed; notes "Emissions"), fuel ``C_αH_β`` (α = 8, β = 18)
and ``Υ = (α + β/4)/Φ`` (eq. 4.35), the atom balances are::

    C:  α     = χ_CO2 + χ_CO
    H:  β     = 2χ_H2O + 2χ_H2 + χ_H + χ_OH
    O:  2Υ    = 2χ_CO2 + χ_CO + χ_H2O + χ_OH + χ_NO + 2χ_O2 + χ_O
    N:  7.52Υ = 2χ_N2 + χ_NO + χ_N                                        (4.36)

and the seven equilibrium relations, eq. 4.37 **as corrected in the notes** (the
reactions H2O ⇌ H2 + ½O2, H2O ⇌ ½H2 + OH and CO2 ⇌ CO + ½O2 carry ``(p/p0)^½``, not
``p/p0``), with ``P = p/p0`` and ``p0 = 1 atm``::

    H2 ⇌ 2H            X_H   = (K1/P)^½ X_H2^½
    O2 ⇌ 2O            X_O   = (K2/P)^½ X_O2^½
    N2 ⇌ 2N            X_N   = (K3/P)^½ X_N2^½
    H2O ⇌ H2 + ½O2     X_H2  = K4 P^-½ X_H2O / X_O2^½
    H2O ⇌ ½H2 + OH     X_OH  = K5 P^-½ X_H2O / X_H2^½
    CO2 ⇌ CO + ½O2     X_CO  = K6 P^-½ X_CO2 / X_O2^½
    ½O2 + ½N2 ⇌ NO     X_NO  = K7 (X_N2 X_O2)^½                           (4.37)

``ln K_i = −ΔG°_i/(R̄T)`` (eq. 4.38) with the standard Gibbs energies of the NASA-7 data in
:mod:`~ptctrl.plant.engine.emissions.thermo_data` (GRI-Mech 3.0).

Solution
--------
Two unknowns suffice: ``v = ½ ln X_O2`` and ``ν = ln n``. Given them, 4.37 turns the C,
H and N balances of 4.36 into one linear equation (for ``X_CO2``) and two quadratics (for
``X_H2^½`` and ``X_N2^½``, positive roots in their cancellation-free form), so every
species follows in closed form and C, H, N are conserved exactly at every iterate. The two
remaining equations are solved by Newton's method in ``(v, ν)``:

* the O balance, rewritten with the C and H balances as the *oxygen excess*
  ``2χ_O2 + χ_O + ½χ_OH + χ_NO − χ_CO − χ_H2 − ½χ_H = 2E``, ``E = Υ − (α + β/4)`` the
  excess O2 of the mixture (moles per mole fuel). Only the small quantities appear, so the
  equation stays well conditioned at Φ = 1 and low temperature, and it is solved in the
  form ``ln(P⁺ + |E| − E) − ln(P⁻ + |E| + E) = 0`` (``P⁺``/``P⁻`` the positive and negative
  sides), which increases monotonically in ``v``;
* ``ln ΣX_i = 0``.

The initial guess comes from the major-species problem (CO2, CO, H2O, H2, O2, N2 with the
water-gas and CO2 dissociation equilibria, no radicals): one scalar monotone equation in the
O2 level, solved by a few Newton steps from the stoichiometric-dissociation, lean (excess
O2) or rich (CO + H2 deficit) asymptote. From it, :data:`DEFAULT_NEWTON_STEPS` full Newton
steps reach round-off (residual < 1e-13) everywhere in T 500–3500 K, p 0.1–200 bar,
Φ 0.4–1.8 (checked on a dense grid in the tests; the stated range of use is T 1000–3000 K,
p 1–100 bar, Φ 0.5–1.6), and the result stays finite, positive and normalised for
T 200–4000 K, so an integrator that strays there gets usable (if unconverged below 500 K)
values. The numpy wrapper uses :data:`WRAPPER_NEWTON_STEPS` steps, enough down to 300 K.

The iterations are unrolled into one CasADi ``SX`` graph, so :data:`equilibrium_mole_fractions`
is an ordinary, explicit, differentiable CasADi Function: it can be called on ``SX``, ``MX``
or numbers, inlined into an ODE right-hand side, differentiated to any order, code-generated
and JIT-compiled, and no nonlinear solver sits on an integrator's Newton path. Its first
derivatives are the implicit-function derivatives ``−(∂F/∂z)⁻¹ ∂F/∂θ`` of the converged
solution: differentiating the last Newton step ``z⁺ = z − J(z)⁻¹F(z, θ)`` gives exactly that
(the dependence on the previous iterate cancels) up to terms of the size of the residual.
:func:`equilibrium_mole_fractions_implicit` builds the same solve as a ``ca.rootfinder``
node (MX) for those who prefer an explicit implicit-function node; both agree to round-off.

Units: ``T`` [K], ``p`` [Pa], ``Φ`` [1]; mole fractions [1]; concentrations [mol/cm³].
"""

from __future__ import annotations

import functools
import math
from typing import TypeAlias

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ptctrl.errors import ParameterError, PtctrlError
from ptctrl.plant.engine.emissions import thermo_data as td
from ptctrl.plant.engine.emissions.thermo_data import P0, R_UNIVERSAL, SPECIES

__all__ = [
    "DEFAULT_NEWTON_STEPS",
    "FUEL_C",
    "FUEL_H",
    "N2_PER_O2",
    "PHI_RANGE",
    "REACTIONS",
    "RESIDUAL_TOLERANCE",
    "T_RANGE",
    "WRAPPER_NEWTON_STEPS",
    "EquilibriumError",
    "build_equilibrium_function",
    "concentrations",
    "equilibrium_composition",
    "equilibrium_constants",
    "equilibrium_details",
    "equilibrium_dict",
    "equilibrium_mole_fractions",
    "equilibrium_mole_fractions_implicit",
    "products_per_mole_fuel",
    "species_index",
    "validate_state",
]

#: Carbon and hydrogen atoms of the fuel (iso-octane, C8H18).
FUEL_C = 8
FUEL_H = 18
#: Moles of N2 per mole of O2 in air (thesis 4.36: 7.52Υ N atoms).
N2_PER_O2 = 3.76
#: Newton steps after the major-species guess (round-off after 4 in the range of use).
DEFAULT_NEWTON_STEPS = 5
#: Newton steps of the scalar major-species guess.
DEFAULT_GUESS_STEPS = 3
#: Newton steps of the numpy wrapper: round-off on all of :data:`T_RANGE` (300–3500 K).
WRAPPER_NEWTON_STEPS = 8
#: Residual above which the numpy wrapper reports non-convergence.
RESIDUAL_TOLERANCE = 1e-9
#: Largest change of ``v`` or ``ν`` in one Newton step (a safeguard; inactive near the root).
_STEP_LIMIT = 2.0
#: Equivalence ratios accepted by the numpy wrapper [1] (brief; the solver converges on 0.4–1.8).
PHI_RANGE = (0.5, 1.6)
#: Temperatures accepted by the numpy wrapper [K]: the range of the NASA-7 data.
T_RANGE = (300.0, 3500.0)


Num: TypeAlias = ca.SX | ca.MX | ca.DM | float


class EquilibriumError(PtctrlError):
    """The equilibrium solve did not converge (residual given in the message)."""


def species_index(name: str) -> int:
    """Position of species ``name`` in :data:`SPECIES` (and in every composition vector)."""
    try:
        return SPECIES.index(name)
    except ValueError:
        raise KeyError(f"unknown species {name!r}; the species are {SPECIES}") from None


# -- equilibrium constants (4.38) ------------------------------------------------------------
#: The seven reactions of eq. 4.37 as ``{species: stoichiometric coefficient}`` (products > 0).
REACTIONS: tuple[dict[str, float], ...] = (
    {"H": 2.0, "H2": -1.0},
    {"O": 2.0, "O2": -1.0},
    {"N": 2.0, "N2": -1.0},
    {"H2": 1.0, "O2": 0.5, "H2O": -1.0},
    {"H2": 0.5, "OH": 1.0, "H2O": -1.0},
    {"CO": 1.0, "O2": 0.5, "CO2": -1.0},
    {"NO": 1.0, "O2": -0.5, "N2": -0.5},
)


def _reaction_coefficients() -> tuple[float, list[list[float]], list[list[float]]]:
    """NASA-7 coefficients of ``−ΔG°/(R̄T)`` per reaction (high and low set), summed once."""
    t_mid = {td.THERMO[s].t_mid for s in SPECIES}
    if len(t_mid) != 1:  # pragma: no cover - guards a future change of the data
        raise ValueError("the reaction polynomials need one common T_mid for all species")
    high = [
        [-sum(nu * td.THERMO[s].high[k] for s, nu in r.items()) for k in range(7)]
        for r in REACTIONS
    ]
    low = [
        [-sum(nu * td.THERMO[s].low[k] for s, nu in r.items()) for k in range(7)] for r in REACTIONS
    ]
    return t_mid.pop(), high, low


_T_MID, _RX_HIGH, _RX_LOW = _reaction_coefficients()


def _minus_g_rt(a: list[float], T: Num, lnT: Num) -> Num:
    # −ΔG°/(R̄T) from summed coefficients, cf. thermo_data.gibbs_RT
    return (
        a[0] * (1 - lnT)
        - T * (a[1] / 2 + T * (a[2] / 6 + T * (a[3] / 12 + T * a[4] / 20)))
        + a[5] / T
        - a[6]
    )


def equilibrium_constants(T: Num) -> list[Num]:
    """``ln K_1 … ln K_7`` of the seven reactions of eq. 4.37 at ``T`` [K] (eq. 4.38).

    ``K_i = exp(−ΔG°_i/(R̄T))`` with ``p0 = 1 atm`` and the Gibbs energies of
    :mod:`~ptctrl.plant.engine.emissions.thermo_data`, in the order of 4.37 (:data:`REACTIONS`):
    H2 ⇌ 2H, O2 ⇌ 2O, N2 ⇌ 2N, H2O ⇌ H2 + ½O2, H2O ⇌ ½H2 + OH, CO2 ⇌ CO + ½O2,
    ½O2 + ½N2 ⇌ NO. The species polynomials are summed per reaction beforehand, so each
    constant costs one polynomial.
    """
    lnT = ca.log(T)
    out = []
    for hi, lo in zip(_RX_HIGH, _RX_LOW, strict=True):
        g_hi, g_lo = _minus_g_rt(hi, T, lnT), _minus_g_rt(lo, T, lnT)
        if isinstance(T, int | float):
            out.append(float(g_hi if T >= _T_MID else g_lo))
        else:
            out.append(ca.if_else(T >= _T_MID, g_hi, g_lo))
    return out


# -- the reduced problem ---------------------------------------------------------------------
def _positive_root(a: Num, b: Num, c: Num) -> Num:
    """Positive root of ``a s² + b s − c = 0`` (a, b, c > 0) without cancellation."""
    return 2 * c / (b + ca.sqrt(b * b + 4 * a * c))


def _factors(lnk: list[Num], half_lnp: Num) -> list[Num]:
    """Constant factors of 4.37 at given ``T, p``: the species as monomials in ``X_O2^½``.

    ``(K1/P)^½, (K2/P)^½, (K3/P)^½, P^½/K4, K5/K4, K6/P^½, K7``.
    """
    lk1, lk2, lk3, lk4, lk5, lk6, lk7 = lnk
    return [
        ca.exp(0.5 * lk1 - half_lnp),
        ca.exp(0.5 * lk2 - half_lnp),
        ca.exp(0.5 * lk3 - half_lnp),
        ca.exp(half_lnp - lk4),
        ca.exp(lk5 - lk4),
        ca.exp(lk6 - half_lnp),
        ca.exp(lk7),
    ]


def _species(v: Num, nu: Num, c: list[Num], atoms: tuple) -> list[Num]:
    """Mole fractions (list of 11) from ``v = ½ ln X_O2``, ``ν = ln n`` (4.37; C, H, N of 4.36).

    ``c`` are the :func:`_factors`. With ``w = X_O2^½``: ``X_CO/X_CO2 = c_CO/w`` closes the C
    balance; with ``s = X_H2^½``, ``X_H2O = c_H2O w s²``, ``X_H = c_H s``, ``X_OH = c_OH w s``
    the H balance is a quadratic in ``s``; with ``t = X_N2^½``, ``X_N = c_N t``,
    ``X_NO = c_NO w t`` the N balance one in ``t``.
    """
    b_c, b_h, _b_o, b_n = atoms
    c_h, c_o, c_n, c_h2o, c_oh, c_co, c_no = c
    n = ca.exp(nu)
    w = ca.exp(v)
    carbon = b_c / (n * (w + c_co))
    q_h2o, q_oh, q_no = c_h2o * w, c_oh * w, c_no * w
    s = _positive_root(2 * n * (1 + q_h2o), n * (c_h + q_oh), b_h)
    t = _positive_root(2 * n, n * (c_n + q_no), b_n)
    x_h2 = s * s
    return [
        carbon * w,
        x_h2 * q_h2o,
        t * t,
        w * w,
        carbon * c_co,
        x_h2,
        c_h * s,
        c_o * w,
        q_oh * s,
        q_no * t,
        c_n * t,
    ]


def _residual(x: list[Num], nu: Num, excess_o2: Num) -> ca.SX | ca.MX | ca.DM:
    """Oxygen-excess form of the O balance and ``ln ΣX`` (both zero at equilibrium)."""
    co2, h2o, n2, o2, co, h2, h, o, oh, no, n = x
    n_tot = ca.exp(nu)
    plus = n_tot * (2 * o2 + o + 0.5 * oh + no)
    minus = n_tot * (co + h2 + 0.5 * h)
    e_abs = ca.fabs(excess_o2)
    r_o = ca.log(plus + e_abs - excess_o2) - ca.log(minus + e_abs + excess_o2)
    r_sum = ca.log(co2 + h2o + n2 + o2 + co + h2 + h + o + oh + no + n)
    return ca.vertcat(r_o, r_sum)


def _atoms(phi: Num, fuel_c: float, fuel_h: float) -> tuple[tuple, Num]:
    """Atoms of C, H, O, N per mole of fuel (4.35, 4.36) and the excess O2 ``E``."""
    upsilon = (fuel_c + fuel_h / 4) / phi
    return (fuel_c, fuel_h, 2 * upsilon, 2 * N2_PER_O2 * upsilon), upsilon - (fuel_c + fuel_h / 4)


def _initial_guess(
    lnk: list[Num], lnp: Num, atoms: tuple, excess_o2: Num, upsilon: Num, n_steps: int
) -> tuple[Num, Num]:
    """``(v, ν)`` of the major-species equilibrium (no radicals) as the Newton start.

    With ``y = 1/(P^½ X_O2^½)`` the moles are ``χ_CO = α K6y/(1 + K6y)``,
    ``χ_H2 = (β/2) K4y/(1 + K4y)``, ``χ_O2 = n₀/(P y²)``, and the oxygen excess
    ``2χ_O2 − χ_CO − χ_H2 = 2E`` decreases monotonically in ``ln y``. Newton in ``ln y``
    starts from the asymptote of the regime: stoichiometric dissociation
    (``2χ_O2 = (αK6 + βK4/2) y``), lean (``χ_O2 = E``) or rich (``χ_CO + χ_H2 = −2E``).
    """
    b_c, b_h, _, _ = atoms
    k4, k6 = ca.exp(lnk[3]), ca.exp(lnk[5])
    n0 = b_c + b_h / 2 + N2_PER_O2 * upsilon + ca.fmax(excess_o2, 0)
    ln_alpha = ca.log(b_c * k6 + b_h / 2 * k4)
    u_stoich = (ca.log(2 * n0) - lnp - ln_alpha) / 3
    u_lean = 0.5 * (ca.log(n0) - lnp - ca.log(ca.fmax(excess_o2, 1e-300)))
    u_rich = ca.log(ca.fmax(-2 * excess_o2, 1e-300)) - ln_alpha
    u = ca.if_else(excess_o2 > 0, ca.fmin(u_stoich, u_lean), ca.fmax(u_stoich, u_rich))
    e_abs = ca.fabs(excess_o2)
    p_ratio = ca.exp(lnp)
    for _ in range(n_steps):
        y = ca.exp(u)
        o2 = n0 / (p_ratio * y * y)
        s6, s4 = k6 * y / (1 + k6 * y), k4 * y / (1 + k4 * y)
        co, h2 = b_c * s6, b_h / 2 * s4
        plus = 2 * o2 + e_abs - excess_o2
        minus = co + h2 + e_abs + excess_o2
        f = ca.log(plus / minus)
        df = -4 * o2 / plus - (co * (1 - s6) + h2 * (1 - s4)) / minus
        u = u - ca.fmax(-1.0, ca.fmin(1.0, f / df))
    n_major = b_c + b_h / 2 + N2_PER_O2 * upsilon + n0 * ca.exp(-2 * u - lnp)
    return -u - 0.5 * lnp, ca.log(n_major)


def _residual_and_step(fuel_c: float, fuel_h: float) -> tuple[ca.Function, ca.Function]:
    """SX Functions ``(z, c, phi) -> (X, F)`` and ``(z, c, phi) -> z⁺`` (one Newton step).

    ``z = (v, ν)``, ``c`` the seven :func:`_factors`. The step is limited to
    ``max|Δz| ≤ 2`` (inactive near the root).
    """
    z = ca.SX.sym("z", 2)
    c = ca.SX.sym("c", 7)
    phi = ca.SX.sym("phi")
    atoms, excess = _atoms(phi, fuel_c, fuel_h)
    x = _species(z[0], z[1], [c[i] for i in range(7)], atoms)
    f = _residual(x, z[1], excess)
    j = ca.jacobian(f, z)
    det = j[0, 0] * j[1, 1] - j[0, 1] * j[1, 0]
    dz = ca.vertcat(
        (j[1, 1] * f[0] - j[0, 1] * f[1]) / det, (j[0, 0] * f[1] - j[1, 0] * f[0]) / det
    )
    scale = 1 / ca.fmax(1, ca.mmax(ca.fabs(dz)) / _STEP_LIMIT)
    resid = ca.Function("equilibrium_residual", [z, c, phi], [ca.vertcat(*x), f])
    step = ca.Function("equilibrium_newton_step", [z, c, phi], [z - scale * dz])
    return resid, step


def _solve(
    T: Num, p: Num, phi: Num, n_newton: int, n_guess: int, fuel_c: float, fuel_h: float
) -> tuple[Num, Num, Num, tuple[Num, Num]]:
    """Unrolled solve in SX; returns ``(X, ν, residual, guess)``."""
    lnk = equilibrium_constants(T)
    lnp = ca.log(p / P0)
    atoms, excess_o2 = _atoms(phi, fuel_c, fuel_h)
    upsilon = (fuel_c + fuel_h / 4) / phi
    guess = _initial_guess(lnk, lnp, atoms, excess_o2, upsilon, n_guess)
    c = ca.vertcat(*_factors(lnk, 0.5 * lnp))
    resid, step = _residual_and_step(fuel_c, fuel_h)
    zk = ca.vertcat(*guess)
    for _ in range(n_newton):
        zk = step(zk, c, phi)
    x, res = resid(zk, c, phi)
    return x, zk[1], res, guess


def build_equilibrium_function(
    n_newton: int = DEFAULT_NEWTON_STEPS,
    n_guess: int = DEFAULT_GUESS_STEPS,
    fuel_c: float = FUEL_C,
    fuel_h: float = FUEL_H,
    name: str = "equilibrium_mole_fractions",
) -> ca.Function:
    """Build the equilibrium Function ``(T [K], p [Pa], Φ [1]) -> X[11]`` (SX, explicit).

    Parameters
    ----------
    n_newton
        Newton steps in ``(v, ν)`` after the guess. The default reaches round-off; fewer
        trade accuracy for speed. Largest relative error of any mole fraction over
        T 1000–3000 K, p 1–100 bar, Φ 0.5–1.6: 4e-2 after one step, 3e-4 after two, 2e-8
        after three, round-off after four (the default, five, keeps a margin and covers
        T 500–3500 K, p 0.1–200 bar, Φ 0.4–1.8).
    n_guess
        Newton steps of the scalar major-species guess.
    fuel_c, fuel_h
        Atoms of C and H of the fuel ``C_αH_β`` (default iso-octane, 8 and 18).
    name
        Name of the Function.

    Returns
    -------
    casadi.Function
        Inputs ``T`` [K], ``p`` [Pa], ``phi`` [1] (scalars); output ``X`` (11×1) in the
        order of :data:`SPECIES`.
    """
    if n_newton < 1 or n_guess < 0:
        raise ParameterError(f"n_newton must be >= 1 and n_guess >= 0, got {n_newton}, {n_guess}")
    T, p, phi = ca.SX.sym("T"), ca.SX.sym("p"), ca.SX.sym("phi")
    x, _nu, _res, _ = _solve(T, p, phi, n_newton, n_guess, fuel_c, fuel_h)
    return ca.Function(name, [T, p, phi], [x], ["T", "p", "phi"], ["X"])


@functools.cache
def _details_function() -> ca.Function:
    """``(T, p, phi) -> (X, n, residual)`` with :data:`WRAPPER_NEWTON_STEPS` steps."""
    T, p, phi = ca.SX.sym("T"), ca.SX.sym("p"), ca.SX.sym("phi")
    x, nu, res, _ = _solve(T, p, phi, WRAPPER_NEWTON_STEPS, DEFAULT_GUESS_STEPS, FUEL_C, FUEL_H)
    return ca.Function(
        "equilibrium_details",
        [T, p, phi],
        [x, ca.exp(nu), res],
        ["T", "p", "phi"],
        ["X", "n", "residual"],
    )


#: The equilibrium Function ``equilibrium_mole_fractions(T [K], p [Pa], phi [1]) -> X[11]``
#: (explicit SX graph of the unrolled solve; see the module docstring).
equilibrium_mole_fractions: ca.Function = build_equilibrium_function()


@functools.cache
def products_per_mole_fuel() -> ca.Function:
    """Function ``(T [K], p [Pa], phi [1]) -> n``: moles of products per mole of fuel ``Σχ_i``.

    With the burned-gas moles ``N_b = p V_b/(R̄ T_b)`` it converts between per-mole-fuel
    and absolute amounts (``N_fuel = N_b/n``).
    """
    T, p, phi = ca.SX.sym("T"), ca.SX.sym("p"), ca.SX.sym("phi")
    _x, nu, _res, _ = _solve(T, p, phi, DEFAULT_NEWTON_STEPS, DEFAULT_GUESS_STEPS, FUEL_C, FUEL_H)
    return ca.Function(
        "products_per_mole_fuel", [T, p, phi], [ca.exp(nu)], ["T", "p", "phi"], ["n"]
    )


@functools.cache
def equilibrium_mole_fractions_implicit() -> ca.Function:
    """The same equilibrium as a ``ca.rootfinder`` node (MX; implicit-function derivatives).

    The residual is that of the unrolled solve, the initial guess the major-species
    estimate; CasADi's ``newton`` rootfinder (tolerance 1e-14) iterates to convergence and
    differentiates by the implicit-function theorem. Slower than
    :data:`equilibrium_mole_fractions` and not callable on ``SX``; useful as an
    independent derivative check and for users who want an explicit implicit node.

    Returns
    -------
    casadi.Function
        ``(T [K], p [Pa], phi [1]) -> X[11]``.
    """
    theta = ca.SX.sym("theta", 3)
    T, p, phi = theta[0], theta[1], theta[2]
    lnk = equilibrium_constants(T)
    lnp = ca.log(p / P0)
    atoms, excess_o2 = _atoms(phi, FUEL_C, FUEL_H)
    upsilon = (FUEL_C + FUEL_H / 4) / phi
    g0 = _initial_guess(lnk, lnp, atoms, excess_o2, upsilon, DEFAULT_GUESS_STEPS)
    c = ca.vertcat(*_factors(lnk, 0.5 * lnp))
    resid, _ = _residual_and_step(FUEL_C, FUEL_H)
    z = ca.SX.sym("z", 2)
    x, f = resid(z, c, phi)
    res = ca.Function("equilibrium_residual", [z, theta], [f])
    species = ca.Function("equilibrium_species", [z, theta], [x])
    guess = ca.Function("equilibrium_guess", [theta], [ca.vertcat(*g0)])
    solver = ca.rootfinder(
        "equilibrium_newton",
        "newton",
        res,
        {"abstol": 1e-14, "max_iter": 50, "error_on_fail": True},
    )
    Tm, pm, phim = ca.MX.sym("T"), ca.MX.sym("p"), ca.MX.sym("phi")
    th = ca.vertcat(Tm, pm, phim)
    zs = solver(guess(th), th)
    return ca.Function(
        "equilibrium_mole_fractions_implicit",
        [Tm, pm, phim],
        [species(zs, th)],
        ["T", "p", "phi"],
        ["X"],
    )


# -- numpy convenience --------------------------------------------------------------------------
def _check(label: str, value: np.ndarray, unit: str, lo: float, hi: float, what: str) -> None:
    arr = np.asarray(value, dtype=float)
    ok = np.isfinite(arr) & (arr >= lo) & (arr <= hi)
    if not ok.all():
        bad = float(arr[~ok].flat[0]) if arr.ndim else float(arr)
        raise ParameterError(f"equilibrium: {label} = {bad:g}{unit} {what}")


def validate_state(
    T: ArrayLike, p: ArrayLike, phi: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check and broadcast ``T`` [K], ``p`` [Pa], ``Φ`` [1]; ParameterError names a bad value.

    ``T`` must be positive and lie in :data:`T_RANGE` (the range of the NASA-7 data), ``p``
    be positive and finite, ``Φ`` lie in :data:`PHI_RANGE`.
    """
    arrays = []
    for label, value in (("T", T), ("p", p), ("phi", phi)):
        try:
            arrays.append(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise ParameterError(f"equilibrium: {label} must be a number, got {value!r}") from None
    try:
        t_arr, p_arr, phi_arr = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(str(a.shape) for a in arrays)
        raise ParameterError(f"equilibrium: T, p, phi do not broadcast ({shapes})") from None
    _check("temperature T", t_arr, " K", np.nextafter(0.0, 1.0), np.inf, "must be > 0")
    _check(
        "temperature T",
        t_arr,
        " K",
        *T_RANGE,
        f"is outside the range of the thermodynamic data, {T_RANGE[0]:g}–{T_RANGE[1]:g} K",
    )
    _check("pressure p", p_arr, " Pa", np.nextafter(0.0, 1.0), np.inf, "must be > 0 and finite")
    _check(
        "equivalence ratio phi",
        phi_arr,
        "",
        *PHI_RANGE,
        f"is outside {PHI_RANGE[0]:g}–{PHI_RANGE[1]:g}",
    )
    return t_arr, p_arr, phi_arr


@functools.cache
def _mapped(n: int) -> ca.Function:
    return _details_function().map(n)


def equilibrium_details(
    T: ArrayLike, p: ArrayLike, phi: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Mole fractions and product moles per mole fuel, with validation and a convergence check.

    Parameters
    ----------
    T
        Temperature [K], scalar or array.
    p
        Pressure [Pa], scalar or array.
    phi
        Fuel/air equivalence ratio [1], scalar or array (arguments broadcast).

    Returns
    -------
    X : numpy.ndarray
        Mole fractions, shape ``broadcast_shape + (11,)``, in the order of :data:`SPECIES`.
    n : numpy.ndarray
        Moles of products per mole of fuel ``Σχ_i``, shape ``broadcast_shape``.

    Raises
    ------
    ParameterError
        For ``T`` outside :data:`T_RANGE` (including ``T ≤ 0``), ``p ≤ 0``, ``Φ`` outside
        :data:`PHI_RANGE` or non-finite values; the message names the value.
    EquilibriumError
        If the residual of the solve exceeds :data:`RESIDUAL_TOLERANCE` (not observed in
        the accepted range).
    """
    # fast path for one state
    if isinstance(T, float | int) and isinstance(p, float | int) and isinstance(phi, float | int):
        if (
            T > 0
            and T_RANGE[0] <= T <= T_RANGE[1]
            and 0 < p < math.inf
            and PHI_RANGE[0] <= phi <= PHI_RANGE[1]
        ):
            x_dm, n_dm, res_dm = _details_function().call([float(T), float(p), float(phi)])
            if max(abs(r) for r in res_dm.nonzeros()) < RESIDUAL_TOLERANCE:
                return np.array(x_dm.nonzeros()), np.array(float(n_dm))
    t_arr, p_arr, phi_arr = validate_state(T, p, phi)
    shape = t_arr.shape
    size = max(t_arr.size, 1)
    f = _details_function() if size == 1 else _mapped(size)
    x, n, res = f(t_arr.reshape(1, -1), p_arr.reshape(1, -1), phi_arr.reshape(1, -1))
    x, n, res = np.asarray(x), np.asarray(n).ravel(), np.asarray(res)
    bad = ~(np.abs(res).max(axis=0) < RESIDUAL_TOLERANCE)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise EquilibriumError(
            f"equilibrium did not converge at T = {t_arr.flat[k]} K, p = {p_arr.flat[k]} Pa, "
            f"phi = {phi_arr.flat[k]} (residual {np.abs(res[:, k]).max():.3g})"
        )
    return x.T.reshape(*shape, len(SPECIES)), n.reshape(shape)


def equilibrium_composition(T: ArrayLike, p: ArrayLike, phi: ArrayLike) -> np.ndarray:
    """Equilibrium mole fractions ``X`` [1] at ``T`` [K], ``p`` [Pa], ``Φ`` [1] (numpy).

    Scalars give shape ``(11,)``, arrays ``broadcast_shape + (11,)``; order
    :data:`SPECIES`. Errors as in :func:`equilibrium_details`.
    """
    return equilibrium_details(T, p, phi)[0]


def equilibrium_dict(T: float, p: float, phi: float) -> dict[str, float]:
    """Equilibrium mole fractions at one state as ``{"CO2": ..., ...}`` (order :data:`SPECIES`)."""
    x = equilibrium_composition(T, p, phi)
    if x.ndim != 1:
        raise ParameterError("equilibrium_dict takes scalar T, p and phi")
    return {s: float(v) for s, v in zip(SPECIES, x, strict=True)}


def concentrations(X: Num | np.ndarray, T: Num | np.ndarray, p: Num | np.ndarray) -> Num:
    """Molar concentrations ``[i] = X_i p/(R̄T)`` [mol/cm³] (Heywood's units, Table 11.1).

    Works on numbers, numpy arrays (broadcast) and CasADi expressions; ``p`` in Pa,
    ``T`` in K.
    """
    factor = p / (R_UNIVERSAL * T) * 1e-6
    return X * factor
