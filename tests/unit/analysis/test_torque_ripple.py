"""Order analysis of shaft torques against signals with a known firing-order content."""

import math

import numpy as np
import pytest

from ptctrl.analysis.torque_ripple import order_amplitude, ripple_by_gear


def _launch_like(n=20000, t_end=4.0):
    t = np.linspace(0.0, t_end, n)
    w = 100.0 + 40.0 * t  # accelerating crank [rad/s]
    theta = 100.0 * t + 20.0 * t**2
    return t, w, theta


def test_order_amplitude_recovers_a_sweeping_firing_component_over_a_trend():
    t, _, theta = _launch_like()
    torque = 150.0 + 12.0 * t + 25.0 * np.cos(2 * theta + 0.4)
    window = theta < theta[0] + 8 * math.pi  # two engine cycles
    amp, ptp = order_amplitude(t[window], theta[window], torque[window])
    assert amp == pytest.approx(25.0, rel=1e-9)
    assert ptp == pytest.approx(50.0, rel=1e-4)  # sampled cosine: peaks within 1e-4


def test_ripple_by_gear_reports_the_attenuation_of_a_known_filter():
    t, w, theta = _launch_like()
    gear = np.where(t < 2.0, 1.0, 2.0)
    pulse = np.cos(2 * theta)
    pump = 120.0 + 30.0 * pulse
    turbine = 200.0 + np.where(gear == 1, 3.0, 0.3) * pulse  # -20 dB in 1st, -40 dB in 2nd
    table = ripple_by_gear(t, theta, pump, turbine, gear, w)
    rows = {r.gear: r for r in table.rows}
    assert set(rows) == {1, 2}
    assert rows[1].attenuation_db == pytest.approx(20.0, abs=1e-6)
    assert rows[2].attenuation_db == pytest.approx(40.0, abs=1e-6)
    assert rows[1].windows > 5
    assert rows[2].engine_rpm > rows[1].engine_rpm


def test_too_short_a_window_is_refused():
    with pytest.raises(ValueError, match="8 samples"):
        order_amplitude(np.arange(3.0), np.arange(3.0), np.arange(3.0))
