"""Modal analysis of a cruise linearization: energy distribution, damping sources and
tip-in amplitude of every mode (package docstring)."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ptctrl.analysis.driveline_modes.constants import ACCELERATION, ENGINE_TORQUE
from ptctrl.analysis.driveline_modes.results import DrivelineMode
from ptctrl.errors import PtctrlError
from ptctrl.linearize.linear_model import LinearModel
from ptctrl.plant import Plant


def _energy_functions(dae: Any) -> ca.Function:
    """``(x, z, u, p) -> (H_E, H_P)`` with ``H_P`` the per-component net-dissipation
    Hessians stacked horizontally, ``z`` eliminated to first order (``δz = Z_x δx``)."""
    n_c = len(dae.energy_names)
    table = ca.reshape(dae.energy_component_expr, 4, n_c) if n_c else ca.SX(4, 0)
    x, z = dae.x, dae.z
    xz = ca.vertcat(x, z)
    if z.numel():
        gz = ca.jacobian(dae.alg_expr, z)
        zx = -ca.solve(gz, ca.jacobian(dae.alg_expr, x))
        J = ca.vertcat(ca.SX.eye(x.numel()), zx)
    else:
        J = ca.SX.eye(x.numel())

    def hess(expr: ca.SX) -> ca.SX:
        H = ca.hessian(expr, xz)[0]
        return ca.mtimes([J.T, H, J])

    stored = hess(ca.sum1(ca.vertcat(table[0, :].T, table[1, :].T))) if n_c else ca.SX(0, 0)
    power = [hess(table[2, j] - table[3, j]) for j in range(n_c)]
    return ca.Function(
        "modal_energy",
        [dae.x, dae.z, dae.u, dae.p],
        [stored, ca.horzcat(*power) if power else ca.SX(x.numel(), 0)],
    )


def modal_analysis(plant: Plant, model: LinearModel) -> tuple[DrivelineMode, ...]:
    """Every mode of ``model`` with its energy distribution, damping sources and tip-in
    amplitude in the :data:`ENGINE_TORQUE` → :data:`ACCELERATION` channel.

    Parameters
    ----------
    plant
        The plant ``model`` was linearized from (for its energy expressions).
    model
        Linear model with its operating point, input :data:`ENGINE_TORQUE` and output
        :data:`ACCELERATION`.

    Returns
    -------
    tuple of DrivelineMode
        Sorted by natural frequency; poles at the origin (held integrators) left out.
    """
    op = model.operating_point
    if op is None:
        raise PtctrlError("the linear model carries no operating point")
    dae = plant.dae(op.modes)
    fn = _energy_functions(dae)
    H_E, H_P = (np.array(m, dtype=float) for m in fn(op.x_vector, op.z_vector, op.u_vector, op.p))
    n = model.A.shape[0]
    H_P = H_P.reshape(n, len(dae.energy_names), n)  # [:, j, :] = component j's Hessian
    carriers = np.nonzero(np.any(np.abs(H_E) > 0.0, axis=1))[0]
    T = dae.expand_matrix(op.p)
    groups = {
        name: tuple(plant.state_names[i] for i in np.nonzero(np.abs(T[:, j]) > 0)[0])
        for j, name in enumerate(dae.x_names)
    }
    lam, V = np.linalg.eig(model.A)
    W = np.linalg.inv(V)
    sub = model.select(inputs=[ENGINE_TORQUE], outputs=[ACCELERATION])
    b, c = sub.B[:, 0], sub.C[0, :]
    scale = max(1.0, float(np.max(np.abs(lam), initial=0.0)))
    modes = []
    for k in np.argsort(np.abs(lam), kind="stable"):
        pole = complex(lam[k])
        if abs(pole) <= 1e-9 * scale or pole.imag < -1e-9 * max(1.0, abs(pole)):
            continue
        v = V[:, k]
        pf = np.abs(W[k, :] * v)
        participation = float(pf[carriers].sum() / pf.sum()) if pf.sum() > 0 else 0.0
        e_total = float(np.real(np.conj(v) @ H_E @ v))
        energy: dict[str, float] = {}
        sources: dict[str, float] = {}
        if e_total > 0.0:
            hv = H_E @ v
            for i in carriers:
                energy[dae.x_names[i]] = float(np.real(np.conj(v[i]) * hv[i]) / e_total)
            for j, comp in enumerate(dae.energy_names):
                d = float(np.real(np.conj(v) @ H_P[:, j, :] @ v)) / (2 * abs(pole) * e_total)
                if abs(d) > 1e-6:
                    sources[comp] = d
        residue = complex((c @ v) * (W[k, :] @ b))
        factor = 2.0 if pole.imag > 1e-9 * max(1.0, abs(pole)) else 1.0
        modes.append(
            DrivelineMode(
                pole=pole,
                frequency_hz=abs(pole) / (2 * np.pi),
                damping_ratio=float(-pole.real / abs(pole)),
                energy=energy,
                damping_sources=sources,
                participation=participation,
                tip_in_amplitude=float(factor * abs(residue / pole)),
                group={name: groups[name] for name in energy},
            )
        )
    return tuple(modes)
