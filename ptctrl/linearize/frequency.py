"""Frequency responses and zero/pole/gain forms of linear models, through python-control.

:func:`frequency_response` evaluates one input → output channel of a
:class:`~ptctrl.linearize.LinearModel` (or any SISO python-control system) on a grid of
angular frequencies. :func:`zpk` gives the channel's zeros, poles and high-frequency gain
``k`` of ``G(s) = k Π(s − z_i) / Π(s − p_j)`` with near pole/zero pairs cancelled, and
:func:`normalised` divides a transfer function by the rigid-inertia reference
``G₀(s) = 1/(J₀ s)`` (a driveline without the compliant element): ``G/G₀ = J₀ s G(s)``,
with the ``s = 0`` pole/zero pair that a free rigid-body integrator leaves cancelled
exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import control as ct
import numpy as np
import scipy.linalg

from ptctrl.errors import PtctrlError
from ptctrl.linearize.linear_model import LinearModel, control_name

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["FrequencyResponse", "Zpk", "cancel_pairs", "frequency_response", "normalised", "zpk"]


@dataclass(frozen=True)
class FrequencyResponse:
    """Gain and phase of one channel over angular frequency.

    Attributes
    ----------
    omega
        Angular frequencies [rad/s], increasing.
    magnitude
        ``|G(jω)|`` in the channel's units (output unit per input unit, or 1 when
        normalised).
    phase
        ``arg G(jω)`` [rad], unwrapped along ``omega``.
    output, input
        Signal paths of the channel (empty for an unnamed system).
    name
        Label for legends and tables (e.g. ``"Gpt"``).
    """

    omega: np.ndarray
    magnitude: np.ndarray
    phase: np.ndarray
    output: str = ""
    input: str = ""
    name: str = ""

    @property
    def names(self) -> tuple[str, str]:
        """``(output, input)`` signal paths."""
        return (self.output, self.input)

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log₁₀ |G(jω)|`` [dB]."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.magnitude)

    @property
    def frequency_hz(self) -> np.ndarray:
        """``ω / 2π`` [Hz]."""
        return self.omega / (2.0 * np.pi)

    def plot(self, ax: Axes | None = None, *, db: bool = True, **kwargs: object) -> Axes:
        """Gain diagram (magnitude over ω on a log axis) on ``ax`` (a new figure if None).

        Parameters
        ----------
        ax
            Matplotlib axes.
        db
            Magnitude in dB (else linear on a log axis).
        **kwargs
            Passed to ``ax.semilogx`` (``label`` defaults to :attr:`name`).
        """
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(6.0, 3.6))
        kwargs.setdefault("label", self.name or f"{self.output} / {self.input}")
        if db:
            ax.semilogx(self.omega, self.magnitude_db, **kwargs)
            ax.set_ylabel("gain [dB]")
        else:
            ax.loglog(self.omega, self.magnitude, **kwargs)
            ax.set_ylabel("gain")
        ax.set_xlabel("ω [rad/s]")
        ax.grid(True, which="both", alpha=0.3)
        return ax


@dataclass(frozen=True)
class Zpk:
    """``G(s) = gain · Π(s − zeros) / Π(s − poles)``.

    Attributes
    ----------
    zeros, poles
        Finite zeros and poles [1/s], sorted by magnitude.
    gain
        High-frequency coefficient ``k = lim_{s→∞} G(s) s^{n_p − n_z}``.
    cancelled
        Pole/zero pairs removed as numerically equal (pole values).
    """

    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    cancelled: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))

    def to_tf(self) -> ct.TransferFunction:
        """python-control transfer function of this ZPK form (real coefficients)."""
        num = self.gain * np.real(np.poly(self.zeros)) if self.zeros.size else [self.gain]
        den = np.real(np.poly(self.poles)) if self.poles.size else [1.0]
        return ct.tf(num, den)

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        """Evaluate ``G(s)``."""
        s = np.asarray(s, dtype=complex)
        num = np.prod(s[..., None] - self.zeros, axis=-1) if self.zeros.size else 1.0
        den = np.prod(s[..., None] - self.poles, axis=-1) if self.poles.size else 1.0
        return self.gain * num / den


def _siso(model: LinearModel | ct.LTI, output: str | None, input: str | None) -> ct.LTI:
    if isinstance(model, LinearModel):
        out = output if output is not None else _only(model.output_names, "output")
        inp = input if input is not None else _only(model.input_names, "input")
        return model.select(inputs=[inp], outputs=[out]).to_ss()
    if model.ninputs == 1 and model.noutputs == 1:
        return model
    if output is None or input is None:
        raise PtctrlError("a MIMO system needs output= and input= names")
    return model[control_name(output), control_name(input)]


def _only(names: tuple[str, ...], what: str) -> str:
    if len(names) != 1:
        raise PtctrlError(f"the model has {len(names)} {what}s ({', '.join(names)}); name one")
    return names[0]


def frequency_response(
    model: LinearModel | ct.LTI,
    output: str | None = None,
    input: str | None = None,
    omega: np.ndarray | None = None,
    *,
    name: str = "",
) -> FrequencyResponse:
    """Frequency response of the channel ``input → output``.

    Parameters
    ----------
    model
        A :class:`LinearModel` (channel chosen by signal path) or a python-control system
        (SISO, or MIMO with names in python-control's ``/`` spelling accepted as paths).
    output, input
        Signal paths; may be omitted when the model has one of each.
    omega
        Angular frequencies [rad/s] (default ``logspace(-1, 3, 400)``).
    name
        Label of the response.

    Returns
    -------
    FrequencyResponse
        Computed with ``control.frequency_response``.
    """
    omega = np.logspace(-1, 3, 400) if omega is None else np.asarray(omega, dtype=float)
    if omega.ndim != 1 or omega.size == 0 or np.any(omega <= 0):
        raise PtctrlError("omega must be a non-empty 1-D array of positive frequencies [rad/s]")
    sys = _siso(model, output, input)
    resp = ct.frequency_response(sys, omega)
    g = np.asarray(resp.complex, dtype=complex).reshape(-1)
    return FrequencyResponse(
        omega=np.asarray(resp.omega, dtype=float).reshape(-1),
        magnitude=np.abs(g),
        phase=np.unwrap(np.angle(g)),
        output=output or "",
        input=input or "",
        name=name,
    )


def cancel_pairs(
    zeros: np.ndarray, poles: np.ndarray, tol: float = 1e-7
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Remove pole/zero pairs closer than ``tol`` times the largest pole magnitude.

    Parameters
    ----------
    zeros, poles
        Finite zeros and poles [1/s].
    tol
        Relative tolerance (to ``max(|poles|, 1)``, the system's fastest time scale).

    Returns
    -------
    (zeros, poles, cancelled)
        The remaining zeros and poles, and the cancelled pole values.
    """
    z = [complex(v) for v in np.asarray(zeros, complex)]
    p = [complex(v) for v in np.asarray(poles, complex)]
    scale = max([1.0, *map(abs, p)])
    cancelled: list[complex] = []
    while z and p:
        dist = np.abs(np.subtract.outer(np.array(z), np.array(p)))
        i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
        if dist[i, j] > tol * scale:
            break
        cancelled.append(p[j])
        del z[i], p[j]
    return _sorted(np.array(z, complex)), _sorted(np.array(p, complex)), np.array(cancelled)


def _sorted(v: np.ndarray) -> np.ndarray:
    """By magnitude, then imaginary part (conjugates adjacent, positive first)."""
    v = np.where(np.abs(v.imag) < 1e-12 * np.maximum(1.0, np.abs(v)), v.real + 0j, v)
    order = np.lexsort((-v.imag, np.round(np.abs(v), 9)))
    return v[order]


def zpk(
    model: LinearModel | ct.StateSpace,
    output: str | None = None,
    input: str | None = None,
    *,
    tol: float = 1e-7,
) -> Zpk:
    """Zeros, poles and high-frequency gain of the channel ``input → output``.

    Poles are the eigenvalues of ``A``, zeros the invariant zeros of ``(A, b, c, d)``
    (python-control ``zeros``, QZ on the balanced realisation; as many as ``n − r`` for
    relative degree ``r``); pairs that coincide within ``tol`` (uncontrollable or
    unobservable modes) are cancelled. The gain is the first non-zero Markov parameter
    ``d`` or ``c A^{r−1} b``.

    Parameters
    ----------
    model
        Linear model (or python-control ``StateSpace``).
    output, input
        Channel signal paths (may be omitted for SISO models).
    tol
        Relative cancellation tolerance, see :func:`cancel_pairs`.
    """
    sys = _siso(model, output, input)
    if not isinstance(sys, ct.StateSpace):
        sys = ct.tf2ss(sys)
    A, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    if n:
        # diagonal similarity: states of very different scales (rad/s and m³/s) otherwise
        # spoil the QZ zeros
        _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        A, b, c = A * scale[None, :] / scale[:, None], b / scale[:, None], c * scale[None, :]
    poles = np.linalg.eigvals(A) if n else np.zeros(0, complex)
    # relative degree r and high-frequency gain: the first non-negligible Markov parameter
    markov, r, vec = float(d[0, 0]), 0, b
    norm_a = max(float(np.linalg.norm(A, 2)), 1e-300) if n else 1.0
    size = np.linalg.norm(c) * np.linalg.norm(b)
    while abs(markov) <= 1e-12 * size * norm_a ** max(r - 1, 0) and r < n:
        r += 1
        markov = float((c @ vec)[0, 0])
        vec = A @ vec
    if markov == 0.0 or abs(markov) <= 1e-12 * size * norm_a ** max(r - 1, 0):
        return Zpk(np.zeros(0, complex), _sorted(poles), 0.0)
    zeros = np.zeros(0, complex)
    if n - r > 0:
        qz = np.asarray(ct.ss(A, b, c, d).zeros(), dtype=complex).reshape(-1)
        qz = qz[np.isfinite(qz)]
        zeros = qz[np.argsort(np.abs(qz))][: n - r]
    zeros, poles, gone = cancel_pairs(zeros, poles, tol)
    return Zpk(zeros, poles, markov, gone)


def normalised(g: Zpk | ct.LTI, J0: float, *, tol: float = 1e-7) -> Zpk:
    """``G(s) / G₀(s)`` with ``G₀ = 1/(J₀ s)``: ``J₀ s G(s)`` in ZPK form.

    The factor ``s`` adds a zero at the origin; a pole of ``G`` at the origin (a free
    rigid-body integrator, e.g. the total angular momentum of a converter with a free
    stator) is cancelled against it, so the result is finite at ``s → 0``.

    Parameters
    ----------
    g
        Transfer function (ZPK form from :func:`zpk`, or a SISO python-control system).
    J0
        Reference inertia [kg·m²]; ``G₀`` is the speed response of a rigid inertia ``J₀``
        to a torque [rad/s per N·m].
    tol
        Relative cancellation tolerance.

    Returns
    -------
    Zpk
        Dimensionless normalised transfer function.
    """
    if not (np.isfinite(J0) and J0 > 0):
        raise PtctrlError(f"normalisation inertia J0 must be positive, got {J0}")
    base = g if isinstance(g, Zpk) else zpk(g if isinstance(g, ct.StateSpace) else ct.tf2ss(g))
    zeros, poles, gone = cancel_pairs(np.append(base.zeros, 0.0), base.poles, tol)
    return Zpk(zeros, poles, base.gain * J0, np.concatenate([base.cancelled, gone]))
