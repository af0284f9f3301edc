"""LinearModel: ``ẋ = A x + B u``, ``y = C x + D u`` about an operating point, with names."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.linearize.operating_point import OperatingPoint

__all__ = ["LinearModel", "Mode", "control_name"]


def control_name(path: str) -> str:
    """A signal path as python-control accepts it (``converter.w_p`` -> ``converter/w_p``)."""
    return path.replace(".", "/")


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of ``A`` as a vibration/decay mode.

    Attributes
    ----------
    pole
        Eigenvalue [1/s].
    natural_frequency
        ``|λ|`` [rad/s].
    damping_ratio
        ``−Re λ / |λ|`` (1 for a real stable pole, NaN for a pole at the origin).
    """

    pole: complex
    natural_frequency: float
    damping_ratio: float

    @property
    def frequency_hz(self) -> float:
        """Natural frequency [Hz]."""
        return self.natural_frequency / (2 * np.pi)


@dataclass(frozen=True)
class LinearModel:
    """Deviation model about ``operating_point``: ``δẋ = A δx + B δu``, ``δy = C δx + D δu``.

    Attributes
    ----------
    A, B, C, D
        State-space matrices (SI units of the named signals).
    state_names, input_names, output_names
        Signal paths of the rows/columns.
    operating_point
        Where the model was linearized.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    operating_point: OperatingPoint | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        n, m, p = len(self.state_names), len(self.input_names), len(self.output_names)
        for label, mat, shape in (
            ("A", self.A, (n, n)),
            ("B", self.B, (n, m)),
            ("C", self.C, (p, n)),
            ("D", self.D, (p, m)),
        ):
            if mat.shape != shape:
                raise PtctrlError(f"LinearModel: {label} has shape {mat.shape}, expected {shape}")

    # -- python-control ---------------------------------------------------------------
    def to_ss(self, name: str | None = None) -> ct.StateSpace:
        """``control.StateSpace`` with the model's state, input and output names.

        python-control reserves ``.`` for ``system.signal`` references, so signal paths
        appear with ``/`` instead (``converter/w_p``); :func:`control_name` converts.
        """
        return ct.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            states=[control_name(n) for n in self.state_names],
            inputs=[control_name(n) for n in self.input_names],
            outputs=[control_name(n) for n in self.output_names],
            name=name,
        )

    def to_tf(self) -> ct.TransferFunction:
        """MIMO ``control.TransferFunction`` (names kept)."""
        return ct.ss2tf(self.to_ss())

    def transfer_function(self, output: str, input: str) -> ct.TransferFunction:
        """SISO transfer function from ``input`` to ``output``, minimal realisation."""
        sub = self.select(inputs=[input], outputs=[output])
        return ct.minreal(ct.ss2tf(sub.to_ss()), verbose=False)

    # -- structure ------------------------------------------------------------------------
    def select(
        self, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
    ) -> LinearModel:
        """The same model restricted to some inputs and outputs (by name)."""
        ins = list(inputs) if inputs is not None else list(self.input_names)
        outs = list(outputs) if outputs is not None else list(self.output_names)
        ii = [_index(self.input_names, n, "input") for n in ins]
        oo = [_index(self.output_names, n, "output") for n in outs]
        return LinearModel(
            self.A,
            self.B[:, ii],
            self.C[oo, :],
            self.D[np.ix_(oo, ii)],
            self.state_names,
            tuple(ins),
            tuple(outs),
            self.operating_point,
        )

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` sorted by natural frequency."""
        eig = np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, complex)
        return eig[np.argsort(np.abs(eig), kind="stable")]

    def modes(self) -> list[Mode]:
        """Poles as (natural frequency, damping ratio); one entry per conjugate pair."""
        out: list[Mode] = []
        for lam in self.poles():
            if lam.imag < -1e-12 * max(1.0, abs(lam)):
                continue
            wn = float(abs(lam))
            zeta = float(-lam.real / wn) if wn > 0 else float("nan")
            out.append(Mode(complex(lam), wn, zeta))
        return out

    def is_stable(self, margin: float = 0.0) -> bool:
        """All poles have real part < ``-margin``."""
        return bool(np.all(self.poles().real < -margin))


def _index(names: tuple[str, ...], name: str, what: str) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise PtctrlError(f"unknown {what} '{name}'; known: {', '.join(names)}") from None
