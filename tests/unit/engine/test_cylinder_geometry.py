"""Slider-crank kinematics: volumes, derivatives and piston speed against independent numbers."""

import math

import numpy as np
import pytest

from ptctrl.plant.engine.cylinder import geometry as g

B, S, L, CR = 0.085, 0.1, 0.17, 10.0


def test_volume_at_dead_centres_and_displacement():
    V_d = math.pi / 4 * B**2 * S
    V_c = V_d / (CR - 1)
    assert float(g.volume(0.0, B, S, L, CR)) == pytest.approx(V_c, rel=1e-14)
    assert float(g.volume(math.pi, B, S, L, CR)) == pytest.approx(V_c + V_d, rel=1e-14)
    assert float(g.volume(math.pi, B, S, L, CR) / g.volume(0.0, B, S, L, CR)) == pytest.approx(CR)


def test_piston_position_matches_the_triangle_of_crank_and_rod():
    # pin height above the crank centre from the geometry: a cos θ + √(l² − a² sin² θ)
    a = S / 2
    for th in np.linspace(-math.pi, math.pi, 13):
        y_pin = a * math.cos(th) + math.sqrt(L**2 - (a * math.sin(th)) ** 2)
        assert float(g.piston_position(th, S, L)) == pytest.approx(a + L - y_pin, abs=1e-15)


def test_derivatives_match_finite_differences():
    h = 1e-6
    for th in np.linspace(-3.0, 3.0, 11):
        fd1 = (g.piston_position(th + h, S, L) - g.piston_position(th - h, S, L)) / (2 * h)
        assert float(g.piston_speed_factor(th, S, L)) == pytest.approx(float(fd1), abs=1e-9)
        fd2 = (g.piston_speed_factor(th + h, S, L) - g.piston_speed_factor(th - h, S, L)) / (2 * h)
        assert float(g.piston_acceleration_factor(th, S, L)) == pytest.approx(float(fd2), abs=1e-8)
        fdV = (g.volume(th + h, B, S, L, CR) - g.volume(th - h, B, S, L, CR)) / (2 * h)
        assert float(g.volume_derivative(th, B, S, L)) == pytest.approx(
            float(fdV), rel=1e-7, abs=1e-14
        )


def test_mean_of_the_instantaneous_piston_speed_is_the_mean_piston_speed():
    w = 3000 * math.pi / 30
    th = np.linspace(0.0, 2 * math.pi, 20001)
    u = np.abs(np.array([float(g.piston_speed(t, w, S, L)) for t in th]))
    mean = np.trapezoid(u, th) / (2 * math.pi)
    assert mean == pytest.approx(2 * S * 3000 / 60, rel=1e-6)  # 2·S·n/60 = 10 m/s


def test_wall_area_is_head_piston_and_exposed_liner():
    V = float(g.volume(1.0, B, S, L, CR))
    liner = math.pi * B * V / (math.pi * B**2 / 4)
    assert float(g.wall_area(V, B)) == pytest.approx(2 * math.pi * B**2 / 4 + liner)
    assert float(g.clearance_height(V, B)) == pytest.approx(V / (math.pi * B**2 / 4))
