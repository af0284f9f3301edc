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
class _Model:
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


def _functions(identifier: str, dae: ModeDae, outputs: Sequence[str]) -> _Model:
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

    return _Model(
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
