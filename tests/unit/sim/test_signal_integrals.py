"""Exact integrals of chosen signals (SolverOptions.integrated_signals)."""

import numpy as np
import pytest

from ptctrl.errors import SimulationError
from ptctrl.examples import clutch_engagement
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import Fixed, Inertia, SpringDamper
from ptctrl.sim import SolverOptions, simulate

J, C, W0 = 0.5, 200.0, 10.0
OMEGA = np.sqrt(C / J)  # 20 rad/s


def _oscillator():
    b = PlantBuilder()
    j, spring, ground = b.add(Inertia("J")), b.add(SpringDamper("k")), b.add(Fixed("ground"))
    b.connect(j.flange_a, spring.flange_a)
    b.connect(spring.flange_b, ground.flange)
    return b.build()


def test_integral_of_an_oscillating_speed_is_exact_between_sparse_samples():
    # samples every 0.25 s, 0.8 of a period: the trapezoid of the samples is meaningless,
    # the quadrature gives the angle w0·sin(ωt)/ω
    res = simulate(
        _oscillator(),
        {"J.J": J, "k.c": C, "k.d": 0.0},
        {},
        2.0,
        x0={"J.w": W0},
        dt=0.25,
        options=SolverOptions(rtol=1e-10, atol=1e-12, integrated_signals=("J.w",)),
    )
    exact = W0 * np.sin(OMEGA * res.t) / OMEGA
    np.testing.assert_allclose(res.integral("J.w"), exact, rtol=0, atol=1e-7)
    trapezoid = np.sum(0.5 * (res["J.w"][1:] + res["J.w"][:-1]) * np.diff(res.t))
    assert abs(trapezoid - exact[-1]) > 0.1  # what sampling alone would give


def test_integral_runs_through_events():
    # the clutch locks at 1.14 s; the slip speed integrates to the angle lost in slipping
    ex = clutch_engagement()
    opts = SolverOptions(rtol=1e-10, atol=1e-12, integrated_signals=("J1.w", "J2.w"))
    res = simulate(ex.plant, ex.params, ex.inputs, ex.t_final, x0=ex.x0, dt=0.5, options=opts)
    assert len(res.events) == 1
    fine = simulate(ex.plant, ex.params, ex.inputs, ex.t_final, x0=ex.x0, dt=1e-4, options=opts)
    for name in ("J1.w", "J2.w"):
        trapezoid = np.sum(0.5 * (fine[name][1:] + fine[name][:-1]) * np.diff(fine.t))
        assert res.integral(name)[-1] == pytest.approx(trapezoid, rel=1e-7)


def test_unknown_integrated_signal_and_missing_integral_are_named():
    ex = clutch_engagement()
    with pytest.raises(SimulationError, match=r"integrated_signals.*.J3.w."):
        simulate(ex.plant, ex.params, ex.inputs, 0.1, x0=ex.x0,
                 options=SolverOptions(integrated_signals=("J3.w",)))  # fmt: skip
    res = simulate(ex.plant, ex.params, ex.inputs, 0.1, x0=ex.x0)
    with pytest.raises(KeyError, match=r"J1.w.*not integrated"):
        res.integral("J1.w")
