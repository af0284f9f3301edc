"""Stroke bookkeeping of :class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine`.

Valve events inside a mode, the per-cycle peak-pressure tracker and the cylinders' start
states: the parts of the acausal crank-angle engine that are not thermodynamics.
"""

from __future__ import annotations

import math

import casadi as ca

from ptctrl.plant.engine import gas
from ptctrl.plant.engine.cylinder import geometry, thermo

__all__ = ["CYLINDERS", "PEAK_BAND", "START", "cylinder_starts", "track_peak", "valve_step"]

#: Cylinder numbers (firing order 1-2-4-3).
CYLINDERS = (1, 2, 3, 4)
#: Pressure band [Pa] over which the peak-pressure tracker lets go (:func:`track_peak`).
PEAK_BAND = 100.0
#: Mode and cycle angle ψ of each cylinder at θ = 0 (cylinder 4 at firing TDC, its
#: first stroke motored).
START = {
    1: ("induction", -2 * math.pi),
    2: ("expansion", math.pi),
    3: ("induction", -math.pi),
    4: ("expansion", 0.0),
}


def valve_step(angle: ca.SX, width: ca.SX | float) -> ca.SX:
    """Smooth 0 → 1 step of a valve event at ``angle = 0`` [rad] over ``width`` [rad].

    IVC and EVO sit at BDC inside a mode (they are not events). A jump of the pressure
    the crank sees (manifold → cylinder at IVC, cylinder → exhaust at EVO) inside a mode
    stalls CVODES's step control, so the valves switch over a fraction of a degree
    instead. At BDC dV/dθ = 0, so the blend changes the charge drawn from the manifold
    (or pushed into the exhaust) only to second order in its width: by about 2e-5 of the
    cycle's charge at the default 0.25°.
    """
    return 0.5 * (1.0 + ca.tanh(angle / width))


def track_peak(rates: dict, s: dict) -> None:
    """Track the cycle's peak pressure (for the Chen–Flynn friction) in ``rates``.

    ``ṗ_peak = max(ṗ, 0)·clip(1 + (p − p_peak)/Δ, 0, 1)`` with Δ = :data:`PEAK_BAND`: it
    follows a rising pressure and holds otherwise, like a switch on ``p ≥ p_peak``, but
    is continuous in the state. The switch made the right-hand side jump where p_peak
    meets p, so CVODES's Newton iteration on the burning cylinder failed (a drive-cycle
    run stalled there); the peak is now within Δ of the true one (1e-4 of a typical peak,
    far below what the friction law resolves).
    """
    follow = ca.fmin(ca.fmax(1.0 + (s["p"] - s["p_peak"]) / PEAK_BAND, 0.0), 1.0)
    rates["p_peak"] = ca.fmax(rates["p"], 0) * follow


def cylinder_starts(
    w: float, p_m: float, T_m: float, spark: float, phi: float
) -> dict[int, dict[str, float]]:
    """Start values of every cylinder at θ = 0 with the default geometry (module doc)."""
    B, S, L, CR = 0.085, 0.1, 0.17, 10.0
    V_d = float(geometry.displaced_volume(B, S))
    eta_v = float(gas.volumetric_efficiency(w, p_m, 1.05e5, CR))
    m_gas = eta_v * V_d * p_m / (gas.R_AIR * T_m)
    T_ivc = T_m + 35.0
    mix = thermo.GasMixture(phi)
    m = m_gas * (1 + phi / thermo.AFR_STOICH)
    out = {}
    for i in CYLINDERS:
        mode, psi = START[i]
        theta0 = -psi - 2 * math.pi
        V = float(geometry.volume(psi, B, S, L, CR))
        start = {
            "m_gas": m_gas,
            "spark": spark,
            "phi": phi,
            "w_cycle": w,
            "T_ivc": T_ivc,
            "theta0": theta0,
            "T_exh": 1000.0,
            "p_peak": 40e5,
            "T_u": T_ivc,
            "T_b": 1500.0,
            "p": p_m,
        }
        if mode == "induction":  # the state p = m R_u T_IVC / V of the intake stroke
            start["p"] = m * float(mix.R_u) * T_ivc / V
        elif psi == 0.0:  # cylinder 4: a motored first stroke from firing TDC
            T_c = T_ivc * CR**0.33
            start |= {"p": m * float(mix.R_b) * T_c / V, "T_b": T_c}
        else:  # cylinder 2: at EVO of a previous cycle
            start |= {"p": m * float(mix.R_b) * 1500.0 / V, "T_b": 1500.0}
        out[i] = start
    return out
