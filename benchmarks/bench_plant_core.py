"""Plant core: assembly time and simulation speed of a rigid-plus-compliant driveline.

Figures: time to assemble a chain of N inertias through gears and shafts, and the
real-time factor of simulating it, against a hand-written CasADi ODE of the same system
integrated the same way (the baseline): the ratio shows what the acausal layer costs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from run import Figure, best_of

from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import IdealGear, Inertia, SpringDamper, TorqueSource
from ptctrl.sim import simulate


def _chain(n_stages: int):
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    prev = src.flange
    for k in range(n_stages):
        j = b.add(Inertia(f"J{k}"))
        g = b.add(IdealGear(f"g{k}"))
        s = b.add(SpringDamper(f"s{k}"))
        b.connect(prev, j.flange_a)
        b.connect(j.flange_b, g.flange_a)
        b.connect(g.flange_b, s.flange_a)
        prev = s.flange_b
    load = b.add(Inertia("load"))
    b.connect(prev, load.flange_a)
    return b.build()


def _params(n_stages: int) -> dict[str, float]:
    out = {"load.J": 2.0}
    for k in range(n_stages):
        out |= {f"J{k}.J": 0.1, f"g{k}.ratio": 1.5, f"s{k}.c": 2e3, f"s{k}.d": 2.0}
    return out


def run(quick: bool):
    n = 4 if quick else 8
    t_assemble = best_of(lambda: _chain(n).dae(), repeat=2)
    yield Figure(f"assemble_chain_{n}_stages", t_assemble * 1e3, "ms")

    plant = _chain(n)
    params = _params(n)
    t_final = 2.0 if quick else 10.0
    res = simulate(plant, params, {"T.tau": 10.0}, t_final, dt=1e-2)
    yield Figure(f"simulate_chain_{n}_real_time_factor", res.real_time_factor, "x")

    # baseline: the same ODE written by hand, integrated step by step by CVODES
    dae = plant.dae()
    p = plant.parameter_vector(params)
    x = ca.SX.sym("x", dae.x.numel())
    ode = ca.Function("ode", [x], [dae.f(x, [], 10.0, p)])(x)
    integ = ca.integrator(
        "base", "cvodes", {"x": x, "ode": ode}, 0.0, 1e-2, {"abstol": 1e-10, "reltol": 1e-8}
    )

    def baseline():
        xk = np.zeros(dae.x.numel())
        for _ in range(round(t_final / 1e-2)):
            xk = np.array(integ(x0=xk)["xf"]).ravel()

    t_base = best_of(baseline, repeat=2)
    yield Figure(f"simulate_chain_{n}_baseline_real_time_factor", t_final / t_base, "x")
    yield Figure(
        f"simulate_chain_{n}_overhead_ratio", res.wall_time_s / t_base, "x baseline wall time"
    )
