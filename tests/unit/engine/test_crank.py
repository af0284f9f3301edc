"""Crankshaft (§4.1.6): inertia torque from Lagrange, second-order excitation, friction."""

import math

import numpy as np
import pytest

from ptctrl.plant.engine.cylinder import crank, geometry

S, L, B = 0.1, 0.17, 0.085
OFFSETS = [0.0, math.pi, 2 * math.pi, 3 * math.pi]  # cylinders 1, 2, 4, 3 (firing order)


def _J(theta: float, m_rec: float = 0.6) -> float:
    return float(crank.effective_inertia(0.4, 0.35, m_rec, [theta + o for o in OFFSETS], S, L))


def test_inertia_torque_is_minus_half_dJ_dtheta_w2():
    # Lagrange: J_eff(θ) ω̇ + ½ J_eff'(θ) ω² = τ; check against a finite difference of J_eff
    w, h = 300.0, 1e-6
    for th in np.linspace(0.0, 2 * math.pi, 9):
        fd = (_J(th + h) - _J(th - h)) / (2 * h)
        tau = float(crank.inertia_torque(0.6, [th + o for o in OFFSETS], w, S, L))
        assert tau == pytest.approx(-0.5 * fd * w**2, rel=1e-6, abs=1e-6)


def test_four_cylinder_inertia_torque_is_second_order():
    w, m_rec, a = 3000 * math.pi / 30, 0.6, S / 2
    th = np.linspace(0.0, 2 * math.pi, 721)[:-1]
    tau = np.array(
        [float(crank.inertia_torque(m_rec, [t + o for o in OFFSETS], w, S, L)) for t in th]
    )
    spectrum = np.abs(np.fft.rfft(tau)) * 2 / th.size
    assert spectrum[1] < 1e-9 * spectrum[2]  # first order cancels in a 1-2-4-3 in-line four
    assert spectrum[3] < 1e-9 * spectrum[2]  # as do all odd orders
    # leading term −2 m a² ω² sin 2θ (higher orders of a/l add a few %)
    assert spectrum[2] == pytest.approx(2 * m_rec * a**2 * w**2, rel=0.03)


def test_piston_friction_is_linear_in_speed_and_its_cycle_work():
    kw = {"mu": 0.008, "skirt_length": 0.025, "skirt_clearance": 25e-6, "ring_length": 0.002,
          "film_a1": 1.5e-6, "film_a2": 3e-6}  # fmt: skip
    t1 = float(crank.piston_friction_torque(1.0, 100.0, B, S, L, **kw))
    t2 = float(crank.piston_friction_torque(1.0, 200.0, B, S, L, **kw))
    assert t2 == pytest.approx(2 * t1)
    # friction work over a revolution equals the integral of the force along the stroke
    th = np.linspace(0.0, 2 * math.pi, 20001)
    w = 300.0
    torque = np.array([float(crank.piston_friction_torque(t, w, B, S, L, **kw)) for t in th])
    force = np.array([float(crank.piston_friction_force(t, w, B, S, L, **kw)) for t in th])
    ds = np.array([float(geometry.piston_speed_factor(t, S, L)) for t in th])
    assert np.trapezoid(torque, th) == pytest.approx(np.trapezoid(force * ds, th), rel=1e-12)
    assert np.all(torque >= -1e-12)  # always opposes the motion


def test_chen_flynn():
    assert float(crank.chen_flynn_fmep(50e5, 10.0, 0.35e5, 0.005, 1e3, 100.0)) == pytest.approx(
        0.35e5 + 0.25e5 + 1e4 + 1e4
    )
