"""Wiebe parameters from a mass-fraction-burned curve (thesis §4.4, eqs. 4.56–4.58).

The model is the burn law of the cylinder (:func:`ptctrl.plant.engine.cylinder.burn.wiebe_rate`)
as an ODE in crank angle, ``dx_b/dθ = f(θ, ξ)``, integrated by CVODES; the parameters ξ are
found by nonlinear least squares (``scipy.optimize.least_squares``, trust-region reflective)
on the residuals ``x_ref(θ_k) − x_b(θ_k; ξ)`` at the samples, with the Jacobian from CasADi's
forward sensitivities of the integrator — least squares "on the CasADi model". (4.58 as
printed sums signed integrals of the error; its least-squares reading, the sum of squared
errors at the samples, is used.)

**Homotopy continuation (4.57), optional.** The ODE is coupled to the data,
``dx/dθ = f(θ, ξ) + ς K_HT (x_ref(θ) − x)``, with ``x_ref`` the measured curve
(piecewise linear); the fit is repeated for ``ς = 1, 0.75, 0.5, 0.25, 0`` (thesis:
``K_HT = 1``, ``Δς = 0.25``), each from the previous optimum. The coupling keeps the model
near the data at the start, which flattens the objective far from the optimum; the last
step is the plain model.

**Identifiability.** ``x_b = 1 − exp(−a((θ − θ₀)/Δθ)^(m+1))`` depends on ``a`` and ``Δθ``
only through ``a/Δθ^(m+1)``: the two cannot be identified together, so with ``m`` either
``a`` (at a given Δθ) or ``Δθ`` (at a given a) is identified; asking for both raises
:class:`~ptctrl.errors.ParameterError`. The start of combustion ``θ₀`` can be added.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.cylinder import burn
from ptctrl.units import deg_to_rad, rad_to_deg

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["HOMOTOPY_STEPS", "WiebeFit", "identify_wiebe", "synthetic_mfb"]

#: Homotopy parameter sequence of the thesis (``Δς = 0.25``).
HOMOTOPY_STEPS = (1.0, 0.75, 0.5, 0.25, 0.0)
_NAMES = ("a", "m", "duration", "theta0")


def synthetic_mfb(
    theta: np.ndarray,
    *,
    a: float = 5.0,
    m: float = 2.0,
    duration: float = deg_to_rad(60),
    theta0: float = deg_to_rad(-30),
    noise: float = 0.01,
    seed: int = 0,
) -> np.ndarray:
    """A Wiebe mass-fraction-burned curve at ``theta`` [rad] with Gaussian noise of standard
    deviation ``noise`` [1] (seeded, reproducible)."""
    x = np.array(
        ca.Function("x", [], [burn.wiebe_fraction(ca.DM(theta), theta0, duration, a, m)])()["o0"]
    ).ravel()
    return x + np.random.default_rng(seed).normal(0.0, noise, x.shape)


@dataclass(frozen=True)
class WiebeFit:
    """The identified Wiebe law and the way there.

    Attributes
    ----------
    values
        ``a``, ``m``, ``duration`` [rad], ``theta0`` [rad]: identified and fixed ones.
    identified
        Names of the identified parameters.
    rms
        Root-mean-square residual at the optimum [1].
    standard_errors
        Linearised standard errors of the identified parameters (from the residual
        variance and the Jacobian at the optimum).
    history
        Per homotopy step (or the single plain fit): ``{"s", "values", "cost", "nfev"}``.
    theta, x_ref
        The data [rad], [1].
    """

    values: dict[str, float]
    identified: tuple[str, ...]
    rms: float
    standard_errors: dict[str, float]
    history: list[dict[str, Any]] = field(default_factory=list)
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    x_ref: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def curve(self, theta: np.ndarray | None = None) -> np.ndarray:
        """The fitted ``x_b(θ)``."""
        th = self.theta if theta is None else theta
        v = self.values
        f = ca.Function(
            "x", [], [burn.wiebe_fraction(ca.DM(th), v["theta0"], v["duration"], v["a"], v["m"])]
        )
        return np.array(f()["o0"]).ravel()

    def plot(self, initial: dict[str, float] | None = None) -> Figure:
        """Data, initial guess and fit (thesis Fig. 4.49)."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        deg = rad_to_deg(self.theta)
        ax.plot(deg, self.x_ref, ".", color="0.5", ms=3, label="reference (noisy)")
        if initial is not None:
            v0 = {**self.values, **initial}
            guess = burn.wiebe_fraction(
                ca.DM(self.theta), v0["theta0"], v0["duration"], v0["a"], v0["m"]
            )
            ax.plot(deg, np.array(ca.DM(guess)).ravel(), "C1--", lw=1.2, label="initial guess")
        ax.plot(deg, self.curve(), "C0", lw=1.6, label="identified")
        v = self.values
        dur = rad_to_deg(v["duration"])
        ax.set_title(f"Wiebe fit: a = {v['a']:.4f}, m = {v['m']:.4f}, Δθ = {dur:.2f}°")
        ax.set_xlabel("crank angle [deg ATDC]")
        ax.set_ylabel("mass fraction burned [-]")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        return fig


class _Model:
    """``x_b`` at the samples and its Jacobian in ``(a, m, duration, theta0, ς)`` (SX, AD).

    With the homotopy coupling, ``x = x_W(θ; ξ) + e`` where ``x_W`` is the Wiebe law (the
    solution of ``dx/dθ = f(θ, ξ)``) and ``e`` the deviation the coupling causes: inserting
    it into 4.57 cancels ``f`` exactly and leaves the linear ODE
    ``de/dθ = λ(d(θ) − e)``, ``d = x_ref − x_W``, ``λ = ςK``, ``e(θ_first) = 0``. With ``d``
    linear between samples (the measured curve is piecewise linear anyway) it is solved
    exactly from sample to sample, ``e⁺ = E(e − d_k) + d_{k+1} − (d_{k+1} − d_k)(1 − E)/(λh)``,
    ``E = exp(−λh)``. This avoids integrating 4.57 itself, whose ``f ∝ s^m`` has an infinite
    slope at the start of combustion for ``m < 1``. For ``ς = 0``, ``e ≡ 0`` and ``x`` is
    the cylinder model's ``x_b``.
    """

    def __init__(self, theta: np.ndarray, x_ref: np.ndarray, gain: float) -> None:
        p = ca.SX.sym("p", 5)  # a, m, duration, theta0, ς
        x_w = burn.wiebe_fraction(ca.DM(theta), p[3], p[2], p[0], p[1])
        d = ca.DM(x_ref) - x_w
        lam = p[4] * gain
        e = [ca.SX(0)]
        for k, h in enumerate(np.diff(theta)):
            lh = lam * float(h)
            E = ca.exp(-lh)
            c = ca.if_else(lh > 1e-12, -ca.expm1(-lh) / ca.fmax(lh, 1e-300), 1.0)
            e.append(E * (e[-1] - d[k]) + d[k + 1] - (d[k + 1] - d[k]) * c)
        x = x_w + ca.vertcat(*e)
        self.f = ca.Function("x_b", [p], [x, ca.jacobian(x, p)])


def identify_wiebe(
    theta: Sequence[float] | np.ndarray,
    x_ref: Sequence[float] | np.ndarray,
    *,
    identify: Sequence[str] = ("a", "m"),
    initial: dict[str, float] | None = None,
    fixed: dict[str, float] | None = None,
    homotopy: bool = False,
    homotopy_gain: float = 1.0,
    steps: Sequence[float] = HOMOTOPY_STEPS,
) -> WiebeFit:
    """Identify Wiebe parameters from a mass-fraction-burned curve.

    Parameters
    ----------
    theta
        Crank angles of the samples [rad], increasing; the first must be at or before the
        start of combustion (the ODE starts there from ``x_b = 0``).
    x_ref
        Measured mass fraction burned at ``theta`` [1].
    identify
        Parameters to find: ``("a", "m")`` (default), ``("m", "duration")``, optionally
        with ``"theta0"``.
    initial
        Start values of the identified parameters (default ``a = m = 1`` as the thesis,
        ``duration = 60°``, ``theta0`` from the data's 1 % crossing).
    fixed
        Values of the parameters not identified (default ``a = 5``, ``duration = 60°``,
        ``theta0`` the data's first sample).
    homotopy
        Use the homotopy continuation of eq. 4.57.
    homotopy_gain, steps
        ``K_HT`` [1/rad] and the sequence of ``ς``.

    Raises
    ------
    ParameterError
        Unknown or unidentifiable parameter sets, or data that are not increasing in θ.
    """
    theta = np.asarray(theta, dtype=float)
    x_ref = np.asarray(x_ref, dtype=float)
    ident = tuple(identify)
    if any(n not in _NAMES for n in ident) or len(set(ident)) != len(ident) or not ident:
        raise ParameterError(f"identify must name some of {_NAMES}, got {ident}")
    if "a" in ident and "duration" in ident:
        raise ParameterError(
            "a and the burn duration cannot be identified together: x_b depends on them only "
            "through a/duration^(m+1); fix one of them"
        )
    if theta.ndim != 1 or theta.size != x_ref.size or theta.size < len(ident) + 2:
        raise ParameterError("theta and x_ref must be 1-D of the same length (> parameters + 1)")
    if np.any(np.diff(theta) <= 0):
        raise ParameterError("theta must increase strictly")
    base = {"a": 5.0, "m": 2.0, "duration": deg_to_rad(60), "theta0": float(theta[0])}
    base |= dict(fixed or {})
    start = {"a": 1.0, "m": 1.0, "duration": deg_to_rad(60)}
    start["theta0"] = (
        float(theta[np.argmax(x_ref > 0.01)]) if np.any(x_ref > 0.01) else base["theta0"]
    )
    start |= dict(initial or {})
    idx = [_NAMES.index(n) for n in ident]
    model = _Model(theta, x_ref, homotopy_gain)
    lower = np.array(
        [{"a": 1e-3, "m": -0.9, "duration": deg_to_rad(1), "theta0": -math.pi}[n] for n in ident]
    )
    upper = np.array(
        [{"a": 50.0, "m": 20.0, "duration": math.pi, "theta0": math.pi}[n] for n in ident]
    )

    def full(z: np.ndarray, s: float) -> np.ndarray:
        p = np.array([base[n] for n in _NAMES] + [s])
        p[idx] = z
        return p

    z = np.clip(np.array([start[n] for n in ident]), lower, upper)
    history = []
    for s in steps if homotopy else (0.0,):

        def residual(zz: np.ndarray, s: float = s) -> np.ndarray:
            x, _ = model.f(full(zz, s))
            return np.array(x).ravel() - x_ref

        def jacobian(zz: np.ndarray, s: float = s) -> np.ndarray:
            _, J = model.f(full(zz, s))
            return np.array(J)[:, idx]

        sol = least_squares(
            residual, z, jac=jacobian, bounds=(lower, upper), xtol=1e-12, ftol=1e-12, gtol=1e-12
        )
        z = sol.x
        history.append(
            {
                "s": s,
                "values": dict(zip(ident, map(float, z), strict=True)),
                "cost": float(sol.cost),
                "nfev": int(sol.nfev),
            }
        )
    r = residual(z, 0.0)
    J = jacobian(z, 0.0)
    dof = max(r.size - len(ident), 1)
    cov = np.linalg.pinv(J.T @ J) * float(r @ r) / dof
    values = {n: float(v) for n, v in zip(_NAMES, full(z, 0.0)[:4], strict=True)}
    return WiebeFit(
        values=values,
        identified=ident,
        rms=float(np.sqrt(np.mean(r**2))),
        standard_errors={n: float(np.sqrt(cov[i, i])) for i, n in enumerate(ident)},
        history=history,
        theta=theta,
        x_ref=x_ref,
    )
