"""NASA-7 thermodynamic data of the eleven burned-gas species, and what follows from it.

Data
----
The coefficients are the GRI-Mech 3.0 thermodynamic data set (file ``thermo30.dat``,
"GRI-Mech Version 3.0 Thermodynamics released 7/30/99", G. P. Smith, D. M. Golden,
M. Frenklach et al., http://combustion.berkeley.edu/gri-mech/version30/text30.html), in
the NASA polynomial format of CHEMKIN-II. The ``note`` of each species is the code of the
original fit as given in that file (e.g. ``TPIS`` = Gurvich et al., *Thermodynamic
Properties of Individual Substances*; the others are source/date codes of the NASA-Lewis
and Burcat fits collected there). The standard state is the ideal gas at ``p0 = 1 atm``.

For each species the polynomials read (Gordon & McBride, NASA SP-273)::

    cp/R   = a1 + a2 T + a3 T² + a4 T³ + a5 T⁴
    h/(RT) = a1 + a2 T/2 + a3 T²/3 + a4 T³/4 + a5 T⁴/5 + a6/T
    s°/R   = a1 ln T + a2 T + a3 T²/2 + a4 T³/3 + a5 T⁴/4 + a7

with the high-temperature set for ``T ≥ T_mid`` and the low-temperature set below. ``h``
includes the enthalpy of formation (elements in their reference state at 298.15 K are
zero), so ``g°/(RT) = h/(RT) − s°/R`` gives the equilibrium constants of thesis eq. 4.38,
``ln Kp = −ΔG°/(R̄T)``.

The functions here take a temperature as a number or a CasADi expression (``SX``/``MX``/
``DM``) and return the same kind; the branch at ``T_mid`` is an ``if_else``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import TypeAlias

import casadi as ca

__all__ = [
    "ATOMIC_MASS",
    "P0",
    "R_UNIVERSAL",
    "SOURCE",
    "SPECIES",
    "THERMO",
    "Nasa7",
    "cp_R",
    "element_matrix",
    "enthalpy_RT",
    "entropy_R",
    "gibbs_RT",
    "molar_mass",
]

#: Where the coefficients come from (named in reports and in the test of the data).
SOURCE = "GRI-Mech 3.0 thermodynamic data (thermo30.dat, 7/30/99), NASA-7 format"

#: Universal gas constant R̄ [J/(mol·K)] (CODATA 2018, exact).
R_UNIVERSAL = 8.314462618
#: Reference pressure of the standard state of the data, 1 atm [Pa].
P0 = 101325.0

#: Species of the burned-gas equilibrium, in the order used throughout the package.
SPECIES: tuple[str, ...] = ("CO2", "H2O", "N2", "O2", "CO", "H2", "H", "O", "OH", "NO", "N")

#: Standard atomic weights [g/mol] (IUPAC conventional values, as used by CHEMKIN/Cantera).
ATOMIC_MASS = MappingProxyType({"C": 12.011, "H": 1.008, "O": 15.999, "N": 14.007})

#: Elements in the column order of :func:`element_matrix`.
ELEMENTS: tuple[str, ...] = ("C", "H", "O", "N")


@dataclass(frozen=True)
class Nasa7:
    """One species' NASA-7 data.

    Attributes
    ----------
    atoms
        Element composition, e.g. ``{"C": 1, "O": 2}``.
    t_low, t_mid, t_high
        Validity range and switch temperature of the two polynomial sets [K].
    high, low
        Coefficients ``a1 … a7`` above and below ``t_mid`` (dimensionless; ``a6`` in K).
    note
        Code of the original fit as given in ``thermo30.dat``.
    """

    atoms: dict[str, int]
    t_low: float
    t_mid: float
    t_high: float
    high: tuple[float, float, float, float, float, float, float]
    low: tuple[float, float, float, float, float, float, float]
    note: str


# fmt: off
#: NASA-7 coefficients of the eleven species, transcribed from GRI-Mech 3.0 ``thermo30.dat``.
THERMO: MappingProxyType[str, Nasa7] = MappingProxyType({
    "CO2": Nasa7(
        {"C": 1, "O": 2}, 200.0, 1000.0, 3500.0,
        high=(3.85746029e00, 4.41437026e-03, -2.21481404e-06, 5.23490188e-10,
              -4.72084164e-14, -4.87591660e04, 2.27163806e00),
        low=(2.35677352e00, 8.98459677e-03, -7.12356269e-06, 2.45919022e-09,
             -1.43699548e-13, -4.83719697e04, 9.90105222e00),
        note="L7/88"),
    "H2O": Nasa7(
        {"H": 2, "O": 1}, 200.0, 1000.0, 3500.0,
        high=(3.03399249e00, 2.17691804e-03, -1.64072518e-07, -9.70419870e-11,
              1.68200992e-14, -3.00042971e04, 4.96677010e00),
        low=(4.19864056e00, -2.03643410e-03, 6.52040211e-06, -5.48797062e-09,
             1.77197817e-12, -3.02937267e04, -8.49032208e-01),
        note="L8/89"),
    "N2": Nasa7(
        {"N": 2}, 300.0, 1000.0, 5000.0,
        high=(2.92664000e00, 1.48797680e-03, -5.68476000e-07, 1.00970380e-10,
              -6.75335100e-15, -9.22797700e02, 5.98052800e00),
        low=(3.29867700e00, 1.40824040e-03, -3.96322200e-06, 5.64151500e-09,
             -2.44485400e-12, -1.02089990e03, 3.95037200e00),
        note="121286"),
    "O2": Nasa7(
        {"O": 2}, 200.0, 1000.0, 3500.0,
        high=(3.28253784e00, 1.48308754e-03, -7.57966669e-07, 2.09470555e-10,
              -2.16717794e-14, -1.08845772e03, 5.45323129e00),
        low=(3.78245636e00, -2.99673416e-03, 9.84730201e-06, -9.68129509e-09,
             3.24372837e-12, -1.06394356e03, 3.65767573e00),
        note="TPIS89"),
    "CO": Nasa7(
        {"C": 1, "O": 1}, 200.0, 1000.0, 3500.0,
        high=(2.71518561e00, 2.06252743e-03, -9.98825771e-07, 2.30053008e-10,
              -2.03647716e-14, -1.41518724e04, 7.81868772e00),
        low=(3.57953347e00, -6.10353680e-04, 1.01681433e-06, 9.07005884e-10,
             -9.04424499e-13, -1.43440860e04, 3.50840928e00),
        note="TPIS79"),
    "H2": Nasa7(
        {"H": 2}, 200.0, 1000.0, 3500.0,
        high=(3.33727920e00, -4.94024731e-05, 4.99456778e-07, -1.79566394e-10,
              2.00255376e-14, -9.50158922e02, -3.20502331e00),
        low=(2.34433112e00, 7.98052075e-03, -1.94781510e-05, 2.01572094e-08,
             -7.37611761e-12, -9.17935173e02, 6.83010238e-01),
        note="TPIS78"),
    "H": Nasa7(
        {"H": 1}, 200.0, 1000.0, 3500.0,
        high=(2.50000001e00, -2.30842973e-11, 1.61561948e-14, -4.73515235e-18,
              4.98197357e-22, 2.54736599e04, -4.46682914e-01),
        low=(2.50000000e00, 7.05332819e-13, -1.99591964e-15, 2.30081632e-18,
             -9.27732332e-22, 2.54736599e04, -4.46682853e-01),
        note="L7/88"),
    "O": Nasa7(
        {"O": 1}, 200.0, 1000.0, 3500.0,
        high=(2.56942078e00, -8.59741137e-05, 4.19484589e-08, -1.00177799e-11,
              1.22833691e-15, 2.92175791e04, 4.78433864e00),
        low=(3.16826710e00, -3.27931884e-03, 6.64306396e-06, -6.12806624e-09,
             2.11265971e-12, 2.91222592e04, 2.05193346e00),
        note="L1/90"),
    "OH": Nasa7(
        {"O": 1, "H": 1}, 200.0, 1000.0, 3500.0,
        high=(3.09288767e00, 5.48429716e-04, 1.26505228e-07, -8.79461556e-11,
              1.17412376e-14, 3.85865700e03, 4.47669610e00),
        low=(3.99201543e00, -2.40131752e-03, 4.61793841e-06, -3.88113333e-09,
             1.36411470e-12, 3.61508056e03, -1.03925458e-01),
        note="RUS78"),
    "NO": Nasa7(
        {"N": 1, "O": 1}, 200.0, 1000.0, 6000.0,
        high=(3.26060560e00, 1.19110430e-03, -4.29170480e-07, 6.94576690e-11,
              -4.03360990e-15, 9.92097460e03, 6.36930270e00),
        low=(4.21847630e00, -4.63897600e-03, 1.10410220e-05, -9.33613540e-09,
             2.80357700e-12, 9.84462300e03, 2.28084640e00),
        note="RUS78"),
    "N": Nasa7(
        {"N": 1}, 200.0, 1000.0, 6000.0,
        high=(2.41594290e00, 1.74890650e-04, -1.19023690e-07, 3.02262450e-11,
              -2.03609820e-15, 5.61337730e04, 4.64960960e00),
        low=(2.50000000e00, 0.00000000e00, 0.00000000e00, 0.00000000e00,
             0.00000000e00, 5.61046370e04, 4.19390870e00),
        note="L6/88"),
})
# fmt: on

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float


def _data(species: str) -> Nasa7:
    try:
        return THERMO[species]
    except KeyError:
        raise KeyError(f"no thermodynamic data for species {species!r}; have {SPECIES}") from None


def _branch(species: str, T: Num, expr: Callable[[tuple[float, ...], Num], Num]) -> Num:
    d = _data(species)
    hi, lo = expr(d.high, T), expr(d.low, T)
    if isinstance(T, int | float):
        return hi if T >= d.t_mid else lo
    return ca.if_else(T >= d.t_mid, hi, lo)


def cp_R(species: str, T: Num) -> Num:
    """Molar heat capacity ``cp/R̄`` [1] of ``species`` at ``T`` [K]."""
    return _branch(species, T, lambda a, t: a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * a[4]))))


def enthalpy_RT(species: str, T: Num) -> Num:
    """Absolute molar enthalpy (formation included) ``h/(R̄T)`` [1] at ``T`` [K]."""
    return _branch(
        species,
        T,
        lambda a, t: (
            a[0] + t * (a[1] / 2 + t * (a[2] / 3 + t * (a[3] / 4 + t * a[4] / 5))) + a[5] / t
        ),
    )


def entropy_R(species: str, T: Num) -> Num:
    """Standard-state (1 atm) molar entropy ``s°/R̄`` [1] at ``T`` [K]."""
    return _branch(
        species,
        T,
        lambda a, t: (
            a[0] * ca.log(t) + t * (a[1] + t * (a[2] / 2 + t * (a[3] / 3 + t * a[4] / 4))) + a[6]
        ),
    )


def gibbs_RT(species: str, T: Num) -> Num:
    """Standard-state molar Gibbs energy ``g°/(R̄T) = h/(R̄T) − s°/R̄`` [1] at ``T`` [K]."""
    return _branch(
        species,
        T,
        lambda a, t: (
            a[0] * (1 - ca.log(t))
            - t * (a[1] / 2 + t * (a[2] / 6 + t * (a[3] / 12 + t * a[4] / 20)))
            + a[5] / t
            - a[6]
        ),
    )


def molar_mass(species: str) -> float:
    """Molar mass of ``species`` [kg/mol] from :data:`ATOMIC_MASS`."""
    return sum(ATOMIC_MASS[e] * n for e, n in _data(species).atoms.items()) * 1e-3


def element_matrix() -> list[list[int]]:
    """Atoms of C, H, O, N (columns) in each species of :data:`SPECIES` (rows)."""
    return [[THERMO[s].atoms.get(e, 0) for e in ELEMENTS] for s in SPECIES]
