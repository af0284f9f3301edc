"""Position feedback on the speed reference (:mod:`ptctrl.mpc.distance_tracking`)."""

from __future__ import annotations

import numpy as np
import pytest

from ptctrl.errors import PtctrlError
from ptctrl.mpc.distance_tracking import DistanceTracking


def test_error_is_the_integral_of_the_speed_error() -> None:
    # 0.3 m/s behind for 20 s, sampled at 0.1 s: 6 m behind, exactly (trapezoid of a constant)
    d = DistanceTracking(time_constant=10.0, max_offset=1.0)
    for k in range(201):
        d.update(0.1 * k, 9.7, 10.0)
    assert d.error == pytest.approx(-6.0, rel=1e-12)
    # the correction asks for e/τ more speed, within its clip
    assert d.offset == pytest.approx(0.6, rel=1e-12)
    d.max_offset = 0.5
    assert d.offset == pytest.approx(0.5)


def test_reference_is_left_alone_where_the_trace_stands() -> None:
    d = DistanceTracking(time_constant=10.0)
    d.update(0.0, 5.0, 5.0)
    d.update(10.0, 4.0, 5.0)  # mean error −0.5 m/s over 10 s: 5 m behind
    ref = d.reference(np.array([0.0, 1.0, 5.0, 12.0]))
    np.testing.assert_allclose(ref, [0.0, 1.0, 5.5, 12.5])
    d.reset()
    assert d.error == 0.0
    assert d.offset == 0.0


def test_closed_loop_error_decays_with_the_time_constant() -> None:
    # a car that follows its (shifted) reference exactly: e' = −e/τ, so e(t) = e0·exp(−t/τ)
    tau, dt = 8.0, 0.01
    d = DistanceTracking(time_constant=tau, max_offset=10.0, moving_speed=0.5)
    d.error = -4.0
    v_ref = 10.0
    for k in range(int(16.0 / dt) + 1):
        v = float(d.reference(np.array([v_ref]))[0])
        d.update(k * dt, v, v_ref)
    assert d.error == pytest.approx(-4.0 * np.exp(-16.0 / tau), rel=0.01)


@pytest.mark.parametrize("name", ["time_constant", "max_offset", "moving_speed"])
def test_bad_settings_name_the_setting(name: str) -> None:
    with pytest.raises(PtctrlError, match=name):
        DistanceTracking(**{name: 0.0})
