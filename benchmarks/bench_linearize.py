"""Exact linearization: ptctrl ``linearize`` against python-control's finite differences.

Both linearize the hybrid converter between two torque sources at the three operating
points of thesis §3.3 (:func:`ptctrl.analysis.converter_damping.converter_operating_points`).
ptctrl differentiates the DAE symbolically (CasADi algorithmic differentiation, with the
implicit-function elimination of algebraic variables); the baseline wraps the same
compiled right-hand side in ``control.nlsys`` and calls ``control.linearize`` (forward
differences, ``eps = 1e-6``).

Figures per operating point: wall time of each (best of several calls), their ratio, and
the largest difference between the Jacobians (column-scaled: ``max |ΔA_ij| / max_i
|A_ij|``), i.e. the finite-difference error of the baseline.

Run ``python benchmarks/run.py linearize`` (or this file directly).
"""

from __future__ import annotations

import control as ct
import numpy as np
from run import Figure, best_of

from ptctrl.analysis.converter_damping import converter_operating_points
from ptctrl.linearize import linearize
from ptctrl.plant.converter.benches import converter_between_torque_sources

OUTPUTS = ["converter.w_p", "converter.w_t", "converter.Q"]


def _nlsys(dae, p: np.ndarray) -> ct.NonlinearIOSystem:
    idx = [dae.signal_names.index(o) for o in OUTPUTS]
    f, signals = dae.f, dae.signals
    return ct.nlsys(
        lambda t, x, u, params: np.array(f(x, [], u, p)).ravel(),
        lambda t, x, u, params: np.array(signals(x, [], u, p)).ravel()[idx],
        states=len(dae.x_names),
        inputs=len(dae.u_names),
        outputs=len(OUTPUTS),
    )


def _scaled_difference(exact: np.ndarray, approx: np.ndarray) -> float:
    scale = np.maximum(np.abs(exact).max(axis=0, keepdims=True), 1e-300)
    return float(np.max(np.abs(approx - exact) / scale))


def run(quick: bool):
    plant = converter_between_torque_sources(variant="hybrid")
    points = converter_operating_points(plant=plant)
    repeat = 5 if quick else 20
    for label, op in points.items():
        dae = plant.dae(op.modes)
        sys = _nlsys(dae, op.p)
        x0, u0 = op.x_vector, op.u_vector

        def exact(op=op):
            return linearize(plant, op, outputs=OUTPUTS)

        def finite(sys=sys, x0=x0, u0=u0):
            return ct.linearize(sys, x0, u0, eps=1e-6)

        exact(), finite()  # warm caches
        t_exact = best_of(exact, repeat=repeat)
        t_fd = best_of(finite, repeat=repeat)
        model, fd = exact(), finite()
        diff = max(
            _scaled_difference(model.A, fd.A),
            _scaled_difference(model.B, fd.B),
            _scaled_difference(model.C, fd.C),
        )
        yield Figure(f"linearize_{label}_ptctrl_time", t_exact * 1e3, "ms")
        yield Figure(f"linearize_{label}_python_control_fd_time", t_fd * 1e3, "ms")
        yield Figure(f"linearize_{label}_time_ratio", t_exact / t_fd, "x python-control")
        yield Figure(f"linearize_{label}_max_jacobian_difference", diff, "relative")


if __name__ == "__main__":
    import sys

    for fig in run("--quick" in sys.argv):
        print(fig.line())
