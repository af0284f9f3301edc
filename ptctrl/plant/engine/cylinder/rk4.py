"""Fixed-step classical Runge–Kutta over a normalised interval, compiled as one function."""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["rk4_phase"]


def rk4_phase(name: str, dae: dict, n: int, jit_opts: dict) -> ca.Function:
    """Classical RK4 over ``τ ∈ [0, 1]`` in ``n`` steps, called like an integrator
    (``x0``, ``p`` -> ``xf`` at the ``n`` step ends); the step loop is compiled with JIT."""
    x, t, p = dae["x"], dae["t"], dae["p"]
    f = ca.Function("f", [x, t, p], [dae["ode"]])
    h = 1.0 / n
    k1 = f(x, t, p)
    k2 = f(x + h / 2 * k1, t + h / 2, p)
    k3 = f(x + h / 2 * k2, t + h / 2, p)
    k4 = f(x + h * k3, t + h, p)
    step = ca.Function("rk4", [x, t, p], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    acc = step.mapaccum(f"{name}_acc", n)
    x0, p0 = ca.MX.sym("x0", x.numel()), ca.MX.sym("p", p.numel())
    xf = acc(x0, ca.DM(np.arange(n) * h).T, p0)
    return ca.Function(name, [x0, p0], [xf], ["x0", "p"], ["xf"], jit_opts)
