"""The result of one closed cycle: states on the output grid and the energy numbers."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.cylinder import burned_kinetics
from ptctrl.plant.engine.cylinder.conditions import CycleConditions, CylinderGeometry

if TYPE_CHECKING:
    from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel

__all__ = ["OBSERVED", "ClosedCycleSolution", "assemble", "observer_functions"]

_E_S = 1e2  # the closed cycle's energy-state scale (100 J)
_IVC, _EVO = -math.pi, math.pi


@dataclass(frozen=True)
class ClosedCycleSolution:
    """States of a closed cycle on its output grid and the energy numbers.

    Attributes
    ----------
    theta
        Crank angle from firing TDC [rad] (phase ends appear twice: before/after the switch).
    phase
        Phase index (0 compression, 1 combustion, 2 expansion) of each sample.
    signals
        Arrays by name, SI units: ``p``, ``T_u`` (NaN after combustion), ``T_b`` (NaN
        before), ``x_b``, ``m_b``, ``V``, ``dV`` [m³/rad], ``W`` (work done so far),
        ``Q`` (wall heat so far), ``Q_chem`` (chemical energy released so far),
        ``dQ_chem`` [J/rad], ``dQ_wall`` [J/rad], ``torque`` (gas torque (p − p_cc)dV/dθ),
        ``U_t``, ``S_L``, ``r_flame`` (Blizard–Keck only, NaN otherwise).
    summary
        ``W``, ``Q``, ``E_chem`` (releasable chemical energy m·q_c), ``E_fuel``
        (m_fuel·LHV), ``U_ivc``, ``U_evo``, ``residual`` (``(U_ivc − U_evo − W − Q)/E_chem``),
        ``T_evo``, ``p_evo``, ``T_exhaust``, ``x_b_evo``, ``m_fuel``, switch angles
        ``theta_c0``, ``theta_c1`` [rad].
    """

    theta: np.ndarray
    phase: np.ndarray
    signals: dict[str, np.ndarray]
    summary: dict[str, float]
    geometry: CylinderGeometry
    conditions: CycleConditions

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


OBSERVED = (
    "p",
    "T_u",
    "T_b",
    "x_b",
    "m_b",
    "V",
    "dV",
    "W",
    "Q",
    "Q_chem",
    "dQ_chem",
    "dQ_wall",
    "torque",
    "U_t",
    "S_L",
    "r_flame",
)


def observer_functions(model: ClosedCycleModel) -> list[ca.Function]:
    """Per phase ``obs(x, θ, P) -> signals`` (SX) of ``model``, in :data:`OBSERVED` order."""
    P = ca.SX.sym("P", len(model.parameter_names))
    q = model.parameters_by_name(P)
    th = ca.SX.sym("theta")
    fns = []
    for k in range(3):
        x = ca.SX.sym("x", model.state_size(k))
        out = model.phase_rates(k, q, th, x)
        s, c = out["signals"], out["c"]
        e = model.energy_index(k)
        vals = {**s, "V": c["V"], "dV": c["dV"], "W": x[e] * _E_S, "Q": x[e + 1] * _E_S}
        vals["Q_chem"] = c["gas"].q_c * s["m_b"]
        vals["torque"] = (s["p"] - q["p_crankcase"]) * c["dV"]
        obs = ca.vertcat(*(vals[n] for n in OBSERVED))
        fns.append(ca.Function(f"obs{k}", [x, th, P], [obs]))
    return fns


def assemble(
    model: ClosedCycleModel,
    P: np.ndarray,
    out: list[np.ndarray],
    geo: CylinderGeometry,
    cond: CycleConditions,
) -> ClosedCycleSolution:
    """Assemble a :class:`ClosedCycleSolution` from the raw outputs of ``model.function``."""
    th0, th1 = (float(v) for v in np.ravel(out[3]))
    bounds = [(_IVC, th0), (th0, th1), (th1, _EVO)]
    thetas, phases, columns = [], [], []
    for k, (ta, tb) in enumerate(bounds):
        X = np.asarray(out[k])
        tau = np.linspace(0.0, 1.0, X.shape[1])
        theta = ta + tau * (tb - ta)
        obs = model.observers()[k].map(X.shape[1])
        P_cols = np.tile(P.reshape(-1, 1), (1, X.shape[1]))
        vals = np.array(obs(X, theta.reshape(1, -1), P_cols))
        thetas.append(theta)
        phases.append(np.full(theta.size, k))
        columns.append(vals)
    values = np.hstack(columns)
    signals = {n: values[i] for i, n in enumerate(OBSERVED)}
    summary = dict(zip(model.SUMMARY, map(float, np.ravel(out[4])), strict=True))
    summary |= {"theta_c0": th0, "theta_c1": th1, "x_b_evo": float(signals["x_b"][-1])}
    if model.emissions:
        signals |= burned_kinetics.kinetic_signals(model, P, out[:3], out[5:7], bounds)
        summary |= {
            "no_ppm": float(signals["NO_ppm"][-1]),
            "co_ppm": float(signals["CO_ppm"][-1]),
        }
    if np.any(~np.isfinite(signals["p"])):
        raise ParameterError(f"closed cycle did not integrate (non-finite pressure) for {cond}")
    return ClosedCycleSolution(
        np.concatenate(thetas), np.concatenate(phases), signals, summary, geo, cond
    )
