"""The CasADi functions of an exported mode: right-hand side, outputs, their forward
directional derivatives, and the structural dependencies on states and inputs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    from ptctrl.plant.dae import ModeDae


@dataclass(frozen=True)
class FmuModel:
    """The CasADi functions and variable names of one exported mode.

    Attributes
    ----------
    identifier
        Model identifier: prefix of the generated C symbols and name of the binary.
    dae
        The exported mode's DAE (an explicit ODE).
    states, inputs, parameters, outputs
        Variable paths in value-reference order of each block.
    ode
        ``(x, u, p) -> xdot``, C function ``<identifier>_ode``.
    out
        ``(x, u, p) -> y`` (the outputs), ``<identifier>_outputs``.
    fwd
        Forward directional derivatives ``(x, u, p, seed_x, seed_u) -> (d_xdot, d_y)``,
        ``<identifier>_fwd``.
    dx_deps, y_deps
        Per derivative and per output: the indices into ``[x; u]`` it depends on
        (structural nonzeros of the Jacobian).
    """

    identifier: str
    dae: ModeDae
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: tuple[str, ...]
    outputs: tuple[str, ...]
    ode: ca.Function
    out: ca.Function
    fwd: ca.Function
    dx_deps: tuple[tuple[int, ...], ...]  # per derivative: indices into [x; u]
    y_deps: tuple[tuple[int, ...], ...]


def model_functions(identifier: str, dae: ModeDae, outputs: Sequence[str]) -> FmuModel:
    """The right-hand side, the ``outputs`` and their forward derivatives of ``dae``.

    Parameters
    ----------
    identifier
        Model identifier (prefix of the CasADi function names).
    dae
        An explicit-ODE mode of the plant.
    outputs
        Signal paths exported as outputs, in this order.

    Returns
    -------
    FmuModel
    """
    idx = [dae.signal_names.index(n) for n in outputs]
    x, u, p = dae.x, dae.u, dae.p
    xdot = ca.densify(dae.ode_expr)
    y = ca.densify(dae.signal_expr[idx]) if idx else ca.SX(0, 1)
    xu = ca.vertcat(x, u)
    seed_x = ca.SX.sym("seed_x", x.numel())
    seed_u = ca.SX.sym("seed_u", u.numel())
    seed = ca.vertcat(seed_x, seed_u)
    d_xdot = ca.densify(ca.jtimes(xdot, xu, seed)) if xu.numel() else ca.SX.zeros(xdot.shape)
    d_y = ca.densify(ca.jtimes(y, xu, seed)) if xu.numel() and y.numel() else ca.SX.zeros(y.shape)
    ode = ca.Function(f"{identifier}_ode", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])
    out = ca.Function(f"{identifier}_outputs", [x, u, p], [y], ["x", "u", "p"], ["y"])
    fwd = ca.Function(
        f"{identifier}_fwd",
        [x, u, p, seed_x, seed_u],
        [d_xdot, d_y],
        ["x", "u", "p", "seed_x", "seed_u"],
        ["d_xdot", "d_y"],
    )

    def deps(expr: ca.SX) -> tuple[tuple[int, ...], ...]:
        if expr.numel() == 0:
            return ()
        if xu.numel() == 0:
            return tuple(() for _ in range(expr.numel()))
        sp = ca.jacobian_sparsity(expr, xu)
        rows, cols = sp.get_triplet()
        out_deps: list[list[int]] = [[] for _ in range(expr.numel())]
        for r, c in zip(rows, cols, strict=True):
            out_deps[r].append(c)
        return tuple(tuple(sorted(d)) for d in out_deps)

    return FmuModel(
        identifier=identifier,
        dae=dae,
        states=dae.x_names,
        inputs=dae.u_names,
        parameters=dae.p_names,
        outputs=tuple(outputs),
        ode=ode,
        out=out,
        fwd=fwd,
        dx_deps=deps(xdot),
        y_deps=deps(y),
    )
