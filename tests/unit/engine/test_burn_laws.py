"""Wiebe and Blizard–Keck building blocks against closed forms and finite differences."""

import math

import numpy as np
import pytest

from ptctrl.plant.engine.cylinder import burn


def test_wiebe_fraction_rate_and_inverse():
    th0, d, a, m = -0.5, math.radians(60), 5.0, 2.0
    assert float(burn.wiebe_fraction(th0, th0, d, a, m)) == 0.0
    assert float(burn.wiebe_fraction(th0 - 0.2, th0, d, a, m)) == 0.0
    assert float(burn.wiebe_fraction(th0 + d, th0, d, a, m)) == pytest.approx(1 - math.exp(-5))
    for x in (0.1, 0.5, 0.9):
        ang = float(burn.wiebe_angle(x, th0, d, a, m))
        assert float(burn.wiebe_fraction(ang, th0, d, a, m)) == pytest.approx(x, rel=1e-12)
    h = 1e-6
    for t in np.linspace(th0 + 0.05, th0 + d, 5):
        fd = (
            burn.wiebe_fraction(t + h, th0, d, a, m) - burn.wiebe_fraction(t - h, th0, d, a, m)
        ) / (2 * h)
        assert float(burn.wiebe_rate(t, th0, d, a, m)) == pytest.approx(float(fd), rel=1e-6)


def test_thesis_wiebe_parameters_leave_unburned_mass():
    # notes: with a = 2.2248 only 89 % burns within the duration
    assert float(burn.wiebe_fraction(1.0, 0.0, 1.0, 2.2248, 2.1169)) == pytest.approx(
        0.892, abs=0.001
    )


def test_burn_duration_correlation_is_positive_relative_trend():
    assert float(burn.burn_duration_factor(10, 3000, 1.0, 30)) == pytest.approx(1.0)
    raw_cr = 3.2989 - 3.3612 * (10 / 7.5) + 1.08 * (10 / 7.5) ** 2
    assert raw_cr > 0  # corrected CR factor (the printed one is negative at CR = 10)
    assert burn.burn_duration_factor(10, 5000, 1.0, 30) > burn.burn_duration_factor(
        10, 2000, 1.0, 30
    )


def test_flame_geometry_cases_and_area_is_dV_dr():
    R = 0.0425
    assert [float(v) for v in burn.flame_geometry(0.005, 0.01, R)] == pytest.approx(
        [2 / 3 * math.pi * 0.005**3, 2 * math.pi * 0.005**2]
    )
    h = 0.01
    assert [float(v) for v in burn.flame_geometry(0.03, h, R)] == pytest.approx(
        [math.pi * h * (0.03**2 - h**2 / 3), 2 * math.pi * 0.03 * h]
    )
    # liner cut, r > R: the notes' formula
    r, z0 = 0.0435, math.sqrt(0.0435**2 - R**2)  # z0 < h
    V_notes = math.pi * R**2 * z0 + math.pi * (r**2 * (h - z0) - (h**3 - z0**3) / 3)
    assert float(burn.flame_geometry(r, h, R)[0]) == pytest.approx(V_notes)
    # filled chamber
    assert float(burn.flame_geometry(math.hypot(R, h), h, R)[0]) == pytest.approx(
        math.pi * R**2 * h
    )
    eps = 1e-7
    for r, hh in ((0.004, 0.01), (0.03, 0.01), (0.0432, 0.01), (0.05, 0.06)):
        fd = (burn.flame_geometry(r + eps, hh, R)[0] - burn.flame_geometry(r - eps, hh, R)[0]) / (
            2 * eps
        )
        assert float(burn.flame_geometry(r, hh, R)[1]) == pytest.approx(float(fd), rel=1e-5)


def test_flame_radius_inverts_the_geometry():
    R = 0.0425
    for r, h in ((0.002, 0.011), (0.02, 0.011), (0.043, 0.011), (0.03, 0.06), (0.07, 0.06)):
        V, A = burn.flame_geometry(r, h, R)
        r2, A2 = burn.flame_radius(V, h, R)
        assert float(r2) == pytest.approx(r, rel=1e-9)
        # the area is tapered in the last 0.1 % of the chamber volume (Lipschitz at the end)
        V_ch = math.pi * R**2 * h
        taper = (V_ch - float(V)) / (V_ch - float(V) + 1e-3 * V_ch)
        assert float(A2) == pytest.approx(float(A) * taper, rel=1e-6)
        if r < 0.04:
            assert taper > 0.99


def test_liner_contact_regularisation_is_local():
    # exact notes' geometry away from the contact, C¹ through it
    R, h = 0.0425, 0.02
    r = R * 1.1
    z0 = math.sqrt(r**2 - R**2)
    V_notes = math.pi * R**2 * z0 + math.pi * (r**2 * (h - z0) - (h**3 - z0**3) / 3)
    assert float(burn.flame_geometry(r, h, R)[0]) == pytest.approx(V_notes, rel=1e-12)

    # dA/dr is bounded across the contact (the unregularised slope −2πr²/√(r² − R²) is not)
    def slope(x: float, e: float = 1e-13) -> float:
        return float(
            (burn.flame_geometry(x + e, h, R)[1] - burn.flame_geometry(x - e, h, R)[1]) / (2 * e)
        )

    scan = [slope(R + d) for d in np.linspace(-1e-6, 1e-5, 221)]
    assert max(abs(v) for v in scan) < 1e4
