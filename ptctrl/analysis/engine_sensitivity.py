"""Sensitivities of the combustion phase to bore and stroke (thesis §4.5, eqs. 4.59–4.63).

The closed cycle of :class:`~ptctrl.plant.engine.cylinder.closed_cycle.ClosedCycleModel`
with the Blizard–Keck entrainment model (the flame-propagation DAE of §4.5: entrained and
burned mass, with the two-zone pressure and temperatures) is one chained CasADi function
of its parameters, so the sensitivities ``L_j = ∂x/∂ξ_j`` of 4.60/4.62 come from CasADi's
forward sensitivity analysis of the CVODES integrators (the variational equations
``L̇ = (∂f/∂x)L + ∂f/∂ξ`` are integrated with the states), and those of the algebraic
outputs — the turbulent speed ``U_t`` (4.61) and the crank torque (4.63) — by the chain
rule on top, all by automatic differentiation. They are compared with central finite
differences of the same model.

Outputs through the combustion phase, from the spark to 99.9 % mass burned (the
Blizard–Keck burn-up tail beyond is non-smooth in the parameters: once the flame has filled
the chamber the front area vanishes like the square root of the remaining volume, a
non-Lipschitz law): ``m_b`` [kg], ``U_t`` [m/s], ``p`` [Pa], ``torque`` [N·m] =
``(p − p_cc)·dV/dθ``; sensitivities per metre of bore and stroke. The trapped mass is held
(0.5 g, Table 4.1), so a larger cylinder has a lower pressure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel
from ptctrl.plant.engine.cylinder.conditions import (
    BlizardKeckLaw,
    CycleConditions,
    CylinderGeometry,
)
from ptctrl.units import rad_to_deg

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["OUTPUTS", "PARAMETERS", "GeometrySensitivity", "geometry_sensitivity"]

#: Outputs whose sensitivities are computed.
OUTPUTS = ("m_b", "U_t", "p", "torque")
#: Parameters (closed-cycle parameter names).
PARAMETERS = ("bore", "stroke")
_UNITS = {"m_b": "kg", "U_t": "m/s", "p": "Pa", "torque": "N·m"}


@dataclass(frozen=True)
class GeometrySensitivity:
    """Sensitivities of the combustion phase and their finite-difference check.

    Attributes
    ----------
    theta
        Crank angle of the samples from the spark to 99.9 % burned [rad ATDC].
    nominal
        ``{output: values}`` at the nominal geometry.
    sensitivity, finite_difference
        ``{(output, parameter): d output / d parameter}`` [output unit per m].
    max_relative_error
        ``{(output, parameter): max |AD − FD| / |FD|`` over the samples where
        ``|FD| > tiny·max|FD|``.
    """

    theta: np.ndarray
    nominal: dict[str, np.ndarray]
    sensitivity: dict[tuple[str, str], np.ndarray]
    finite_difference: dict[tuple[str, str], np.ndarray]
    max_relative_error: dict[tuple[str, str], float]
    geometry: CylinderGeometry = field(default_factory=CylinderGeometry)
    tiny: float = 0.05

    def plot(self) -> dict[str, Figure]:
        """One figure per output: the sensitivities to bore and stroke (thesis Figs.
        4.50/4.51, 4.53/4.54, 4.56/4.57, 4.59/4.60), AD lines and FD markers."""
        import matplotlib.pyplot as plt

        deg = rad_to_deg(self.theta)
        figs = {}
        for out in OUTPUTS:
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(6.5, 5.5))
            for ax, par in zip(axes, PARAMETERS, strict=True):
                ax.plot(deg, self.sensitivity[out, par], "C0", lw=1.5, label="forward sensitivity")
                step = max(1, deg.size // 40)
                ax.plot(deg[::step], self.finite_difference[out, par][::step], "C3.", ms=4,
                        label="central difference")  # fmt: skip
                ax.set_ylabel(f"∂{out}/∂{par} [{_UNITS[out]}/m]")
                ax.grid(True, alpha=0.3)
                ax.legend(fontsize=8)
            axes[-1].set_xlabel("crank angle [deg ATDC]")
            fig.suptitle(f"Sensitivity of {out} to bore and stroke")
            figs[f"sensitivity_{out}"] = fig
        return figs

    def variations_plot(self, fraction: float = 0.05) -> Figure:
        """Nominal outputs and their first-order change for ±``fraction`` of bore and stroke
        (the perturbation plots 4.52, 4.55, 4.58, 4.61)."""
        import matplotlib.pyplot as plt

        deg = rad_to_deg(self.theta)
        fig, axes = plt.subplots(2, 2, figsize=(9, 6))
        g = {"bore": self.geometry.bore, "stroke": self.geometry.stroke}
        for ax, out in zip(axes.ravel(), OUTPUTS, strict=True):
            ax.plot(deg, self.nominal[out], "k", lw=1.5, label="nominal")
            for par, color in (("bore", "C0"), ("stroke", "C1")):
                d = self.sensitivity[out, par] * fraction * g[par]
                ax.plot(deg, self.nominal[out] + d, color, lw=1, label=f"+{fraction:.0%} {par}")
                ax.plot(deg, self.nominal[out] - d, color, lw=1, ls="--")
            ax.set_title(out)
            ax.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        return fig


class _SensitivityModel(ClosedCycleModel):
    """The closed cycle with CVODES's error test on the states only: the flame geometry
    has kinks (the flame reaching the piston and the liner, filling the chamber) where the
    sensitivity equations' coefficients jump, and an error test on the sensitivities there
    ends in step-size failures. The states, which the sensitivities follow, keep their
    tight tolerance; the finite differences check the result."""

    def integrator_options(self) -> dict:
        return {**super().integrator_options(), "fsens_err_con": False}


def _outputs_function(model: ClosedCycleModel) -> ca.Function:
    """``(P) -> [m_b; U_t; p; torque]`` on the combustion grid (MX over the chain)."""
    P = ca.MX.sym("P", len(model.parameter_names))
    outs = model.function(P)
    X = outs[1]
    th0, th1 = outs[3][0], outs[3][1]
    n = X.shape[1]
    tau = ca.DM(np.linspace(0.0, 1.0, n)).T
    theta = th0 + tau * (th1 - th0)
    obs = model.observers()[1].map(n)(X, theta, ca.repmat(P, 1, n))
    rows = {name: model.OBSERVED.index(name) for name in ("m_b", "U_t", "p", "torque")}
    values = ca.vertcat(*(obs[rows[o], :] for o in OUTPUTS))
    return ca.Function("combustion_outputs", [P], [values, theta])


def geometry_sensitivity(
    geometry: CylinderGeometry | None = None,
    conditions: CycleConditions | None = None,
    *,
    relative_step: float = 1e-3,
    points: int = 240,
    tiny: float = 0.05,
    burned_fraction: float = 0.999,
) -> GeometrySensitivity:
    """Forward sensitivities of ``m_b``, ``U_t``, ``p`` and crank torque to bore and stroke.

    Parameters
    ----------
    geometry, conditions
        Nominal cylinder and operating point (default Table 4.1 at 3000 rpm, 0.5 g,
        spark 30° BTDC, Blizard–Keck burn).
    relative_step
        Relative step of the central differences.
    points
        Samples of the combustion phase.
    tiny
        Samples where ``|FD|`` is below ``tiny`` times its maximum do not count in the error
        (near zero crossings the relative error is meaningless).
    burned_fraction
        End of the window: the first sample where this fraction of the charge has burned.
    """
    geo = geometry or CylinderGeometry()
    cond = conditions or CycleConditions(burn=BlizardKeckLaw())
    model = _SensitivityModel(
        "bk", burned_gas="frozen", rtol=1e-8, atol=1e-10, points=(24, points, 10)
    )
    P0 = model.parameter_vector(geo, cond)
    F = _outputs_function(model)
    idx = [model.parameter_names.index(p) for p in PARAMETERS]
    xi = ca.MX.sym("xi", len(PARAMETERS))  # only the two directions of interest
    entries = [ca.MX(float(v)) for v in P0]
    for j, i in enumerate(idx):
        entries[i] = xi[j]
    values, theta = F(ca.vertcat(*entries))
    flat = ca.vec(values.T)  # output blocks: all samples of m_b, then U_t, p, torque
    J = ca.Function("J", [xi], [ca.jacobian(flat, xi), flat, theta])
    Jn, v0, th = (np.array(a) for a in J(P0[idx]))
    n = th.size
    m = P0[model.parameter_names.index("m")]
    burned = v0[:n].ravel() / m
    keep = (
        np.arange(n) <= np.argmax(burned > burned_fraction)
        if np.any(burned > burned_fraction)
        else np.ones(n, bool)
    )
    nominal = {o: v0[i * n : (i + 1) * n].ravel()[keep] for i, o in enumerate(OUTPUTS)}
    sens, fd, err = {}, {}, {}
    for j, par in enumerate(PARAMETERS):
        h = relative_step * P0[idx[j]]
        Pp, Pn = P0.copy(), P0.copy()
        Pp[idx[j]] += h
        Pn[idx[j]] -= h
        vp, vn = (np.array(F(Pv)[0]).ravel() for Pv in (Pp, Pn))  # row-major: output blocks
        d_fd = (vp - vn) / (2 * h)
        for i, out in enumerate(OUTPUTS):
            rows = slice(i * n, (i + 1) * n)
            s_ad, s_fd = Jn[rows, j][keep], d_fd[rows][keep]
            mask = np.abs(s_fd) > tiny * np.max(np.abs(s_fd))
            sens[out, par], fd[out, par] = s_ad, s_fd
            err[out, par] = float(np.max(np.abs(s_ad[mask] - s_fd[mask]) / np.abs(s_fd[mask])))
    return GeometrySensitivity(th.ravel()[keep], nominal, sens, fd, err, geo, tiny)
