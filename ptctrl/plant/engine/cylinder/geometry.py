"""Slider-crank kinematics of one cylinder as pure CasADi (or numeric) expressions.

Equation numbers are the thesis's (Chapter 4); "notes" is ``engine-model-notes.md``, whose
corrected forms are implemented. Crank angle ``θ`` [rad] is measured from top dead centre
(TDC) of the cylinder, positive in the direction of rotation; every function accepts
CasADi ``SX``/``MX`` symbols or floats and returns an expression of the same kind.

Symbols: bore ``B`` [m], stroke ``S`` [m], crank radius ``a = S/2`` [m], connecting-rod
length ``l`` [m] (Table 4.1: 0.17 m; Table 4.2 says 0.18 m — a parameter), compression
ratio ``r_c`` [1].
"""

from __future__ import annotations

import math
from typing import TypeAlias

import casadi as ca

__all__ = [
    "clearance_height",
    "clearance_volume",
    "displaced_volume",
    "piston_acceleration_factor",
    "piston_area",
    "piston_position",
    "piston_speed",
    "piston_speed_factor",
    "volume",
    "volume_derivative",
    "wall_area",
]

Num: TypeAlias = ca.SX | ca.MX | ca.DM | float


def piston_area(bore: Num) -> Num:
    """Piston crown area ``A_p = πB²/4`` [m²]."""
    return math.pi / 4 * bore**2


def displaced_volume(bore: Num, stroke: Num) -> Num:
    """Displaced (swept) volume of one cylinder ``V_d = πB²S/4`` [m³]."""
    return piston_area(bore) * stroke


def clearance_volume(bore: Num, stroke: Num, compression_ratio: Num) -> Num:
    """Clearance volume ``V_c = V_d/(r_c − 1)`` [m³] (notes)."""
    return displaced_volume(bore, stroke) / (compression_ratio - 1)


def _root(theta: Num, stroke: Num, rod: Num) -> Num:
    """``√(l² − a² sin²θ)`` [m]."""
    a = stroke / 2
    return ca.sqrt(rod**2 - (a * ca.sin(theta)) ** 2)


def piston_position(theta: Num, stroke: Num, rod: Num) -> Num:
    """Distance of the piston from its TDC position [m].

    ``s(θ) = a + l − a cos θ − √(l² − a² sin²θ)``; 0 at TDC, ``S`` at BDC.
    """
    a = stroke / 2
    return a + rod - a * ca.cos(theta) - _root(theta, stroke, rod)


def volume(theta: Num, bore: Num, stroke: Num, rod: Num, compression_ratio: Num) -> Num:
    """Cylinder volume [m³], eq. 4.7 as corrected in the notes.

    ``V(θ) = V_c + (πB²/4)(l + a − a cos θ − √(l² − a² sin²θ))`` (the printed 4.7 has a
    half prefactor and the wrong sign).
    """
    return clearance_volume(bore, stroke, compression_ratio) + piston_area(bore) * piston_position(
        theta, stroke, rod
    )


def piston_speed_factor(theta: Num, stroke: Num, rod: Num) -> Num:
    """``ds/dθ = a sin θ (1 + cos θ/√((l/a)² − sin²θ))`` [m/rad].

    The piston speed is ``U_p = ds/dθ · ω``; with ``S̄_p = Sω/π`` this is eq. 4.42
    ``U_p = S̄_p (π/2) sin θ (1 + cos θ/√((l/a)² − sin²θ))`` with the root corrected as in
    the notes (the printed 4.42 and 4.51 have ``√(l/a − sin²θ)``).
    """
    a = stroke / 2
    s, c = ca.sin(theta), ca.cos(theta)
    return a * s * (1 + c / ca.sqrt((rod / a) ** 2 - s**2))


def piston_acceleration_factor(theta: Num, stroke: Num, rod: Num) -> Num:
    """``d²s/dθ² = a cos θ + a² cos 2θ/q + a⁴ sin²θ cos²θ/q³`` [m/rad²], ``q = √(l² − a² sin²θ)``.

    With constant crank speed the piston acceleration is ``d²s/dθ² · ω²``; the product
    ``m_rec (ds/dθ)(d²s/dθ²) ω²`` is the inertia torque of a reciprocating mass (§4.1.6).
    """
    a = stroke / 2
    s, c = ca.sin(theta), ca.cos(theta)
    q = _root(theta, stroke, rod)
    return a * c + a**2 * (c**2 - s**2) / q + a**4 * s**2 * c**2 / q**3


def piston_speed(theta: Num, w: Num, stroke: Num, rod: Num) -> Num:
    """Instantaneous piston speed ``U_p = (ds/dθ)·ω`` [m/s] (4.42 corrected), ω in rad/s."""
    return piston_speed_factor(theta, stroke, rod) * w


def volume_derivative(theta: Num, bore: Num, stroke: Num, rod: Num) -> Num:
    """``dV/dθ = (πB²/4)·ds/dθ`` [m³/rad]."""
    return piston_area(bore) * piston_speed_factor(theta, stroke, rod)


def wall_area(V: Num, bore: Num) -> Num:
    """Heat-transfer area of the chamber ``A_w = πB²/2 + 4V/B`` [m²] (notes).

    Head and piston crown (``2·πB²/4``) plus the exposed liner ``πB·V/(πB²/4)``.
    """
    return math.pi * bore**2 / 2 + 4 * V / bore


def clearance_height(V: Num, bore: Num) -> Num:
    """Height of a flat chamber of volume ``V`` over the bore, ``h = V/(πB²/4)`` [m]."""
    return V / piston_area(bore)
