"""Exact Jacobian linearization of an assembled plant about an operating point.

For the semi-explicit DAE ``ẋ = f(x, z, u)``, ``0 = g(x, z, u)``, outputs
``y = h(x, z, u)``, the algebraic variables are eliminated through the implicit-function
theorem (``g_z`` must be regular: index 1):

    A = f_x − f_z g_z⁻¹ g_x        B = f_u − f_z g_z⁻¹ g_u
    C = h_x − h_z g_z⁻¹ g_x        D = h_u − h_z g_z⁻¹ g_u

All partial derivatives are exact (CasADi algorithmic differentiation). Mass matrices
need no special treatment: the assembler already solved the linear mass-matrix blocks
(``M ẋ = F``) symbolically, and any that it kept implicit are algebraic variables here.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ptctrl.errors import OperatingPointError, PtctrlError
from ptctrl.linearize.linear_model import LinearModel
from ptctrl.linearize.operating_point import OperatingPoint
from ptctrl.plant.dae import ModeDae
from ptctrl.plant.plant import Plant

__all__ = ["jacobians", "linearize"]


def jacobians(dae: ModeDae, outputs: Sequence[str]) -> ca.Function:
    """CasADi Function ``(x, z, u, p) -> (A, B, C, D)`` for the named outputs."""
    idx = [_signal_index(dae, name) for name in outputs]
    y = dae.signal_expr[idx] if idx else ca.SX(0, 1)
    x, z, u = dae.x, dae.z, dae.u
    f, g = dae.ode_expr, dae.alg_expr
    fx, fu = ca.jacobian(f, x), ca.jacobian(f, u)
    hx, hu = ca.jacobian(y, x), ca.jacobian(y, u)
    if z.numel():
        gz = ca.jacobian(g, z)
        gx, gu = ca.jacobian(g, x), ca.jacobian(g, u)
        fz, hz = ca.jacobian(f, z), ca.jacobian(y, z)
        zx = -ca.solve(gz, gx)
        zu = -ca.solve(gz, gu)
        fx, fu = fx + ca.mtimes(fz, zx), fu + ca.mtimes(fz, zu)
        hx, hu = hx + ca.mtimes(hz, zx), hu + ca.mtimes(hz, zu)
    return ca.Function(
        "linearization",
        [x, z, u, dae.p],
        [fx, fu, hx, hu],
        ["x", "z", "u", "p"],
        ["A", "B", "C", "D"],
    )


def _signal_index(dae: ModeDae, name: str) -> int:
    try:
        return dae.signal_names.index(name)
    except ValueError:
        import difflib

        close = difflib.get_close_matches(name, dae.signal_names, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise PtctrlError(f"no signal '{name}' to use as output{hint}") from None


def linearize(
    plant: Plant,
    op: OperatingPoint,
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
) -> LinearModel:
    """Linear model of ``plant`` about ``op`` in the operating point's modes.

    Parameters
    ----------
    plant
        The assembled plant ``op`` belongs to.
    op
        Operating point from :func:`~ptctrl.linearize.find_operating_point`.
    inputs
        Inputs to keep (default all plant inputs).
    outputs
        Signal paths to use as outputs (default: the plant's real outputs, or the mode
        states when it has none). Any named signal works, e.g. ``"converter.w_t"``.

    Returns
    -------
    LinearModel
        With the operating point attached; ``.to_ss()`` gives a named
        ``control.StateSpace``.

    Raises
    ------
    OperatingPointError
        If ``g_z`` is singular at ``op`` (not index 1 there).
    """
    dae = plant.dae(op.modes)
    if outputs is None:
        outputs = dae.y_names if dae.y_names else dae.x_names
    fn = jacobians(dae, list(outputs))
    x, z, u = _vectors(dae, op)
    if dae.z.numel():
        gz = np.array(
            ca.Function("gz", [dae.x, dae.z, dae.u, dae.p], [ca.jacobian(dae.alg_expr, dae.z)])(
                x, z, u, op.p
            )
        )
        if np.linalg.cond(gz) > 1e14:
            raise OperatingPointError(
                f"algebraic Jacobian g_z is singular at the operating point of mode {op.modes}: "
                "the DAE is not index 1 there"
            )
    A, B, C, D = (np.array(m, dtype=float) for m in fn(x, z, u, op.p))
    model = LinearModel(A, B, C, D, dae.x_names, dae.u_names, tuple(outputs), op)
    return model.select(inputs=inputs) if inputs is not None else model


def _vectors(dae: ModeDae, op: OperatingPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        x = np.array([op.x[n] for n in dae.x_names])
        z = np.array([op.z[n] for n in dae.z_names])
        u = np.array([op.u[n] for n in dae.u_names])
    except KeyError as exc:
        raise OperatingPointError(
            f"operating point does not match mode {dae.mode}: missing {exc}"
        ) from None
    return x, z, u
