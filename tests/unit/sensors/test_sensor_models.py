"""Sensor models: sampling, quantisation, seeded noise, delay, crank-tooth timing, config."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptctrl.errors import ParameterError
from ptctrl.sensors import CHANNELS, CrankToothSensor, SampledSensor, SensorSet


def _feed(sensor: SampledSensor, signal, dt: float, t_end: float) -> list[tuple[float, float]]:
    out = []
    for k in range(round(t_end / dt) + 1):
        t = k * dt
        sensor.sample(t, signal(t))
        out.append((t, sensor.read(t)))
    return out


def test_sampled_sensor_holds_between_samples_and_quantises() -> None:
    s = SampledSensor("x", period=0.02, resolution=0.5)
    readings = _feed(s, lambda t: 10.0 * t, 0.01, 1.0)
    values = np.array([r for _, r in readings])
    # on the resolution grid, and one new value every second tick (20 ms at 10 ms ticks)
    assert np.allclose(values / 0.5, np.round(values / 0.5))
    assert values[3] == values[2]  # held
    assert abs(values[-1] - 10.0) <= 0.25


def test_sampled_sensor_delay_shifts_the_signal() -> None:
    delay = 0.03
    s = SampledSensor("x", period=0.01, delay=delay)
    readings = dict(_feed(s, lambda t: t, 0.01, 0.5))
    for t in (0.1, 0.25, 0.4):
        assert readings[round(t, 2)] == pytest.approx(t - delay, abs=1e-9)


def test_noise_is_seeded_and_has_its_standard_deviation() -> None:
    a = SampledSensor("x", period=0.01, noise=2.0, seed=(0, 3))
    b = SampledSensor("x", period=0.01, noise=2.0, seed=(0, 3))
    c = SampledSensor("x", period=0.01, noise=2.0, seed=(1, 3))
    ra = [r for _, r in _feed(a, lambda t: 0.0, 0.01, 20.0)]
    rb = [r for _, r in _feed(b, lambda t: 0.0, 0.01, 20.0)]
    rc = [r for _, r in _feed(c, lambda t: 0.0, 0.01, 20.0)]
    assert ra == rb
    assert ra != rc
    # 2001 samples: the sample std is within ~5 % of 2 (3 sigma of its estimate)
    assert np.std(ra) == pytest.approx(2.0, rel=0.05)
    a.reset(0.0)
    assert [r for _, r in _feed(a, lambda t: 0.0, 0.01, 20.0)] == ra  # reset re-seeds


def test_crank_constant_speed_within_timer_resolution() -> None:
    w = 2000 * math.pi / 30
    s = CrankToothSensor(period=0.01, timer_resolution=1e-6)
    for k in range(51):
        s.sample(k * 0.01, w)
    # 30 positions at 2000 rpm take 15 ms: a 1 us error is 1/15000 of the speed
    assert s.read(0.5) == pytest.approx(w, rel=2 / 15000)
    # the 60-2 gap: the per-tooth speed is the angle over the time, gap or not
    speeds = np.array([v for _, v in s.tooth_speeds])
    assert np.allclose(speeds, w, rtol=1e-3)


def test_crank_tooth_timing_shows_the_firing_ripple_and_the_segment_averages_it() -> None:
    # a four-cylinder at 1500 rpm fires at 50 Hz: +-5 % speed ripple
    w0, amp, f = 1500 * math.pi / 30, 0.05 * 1500 * math.pi / 30, 50.0
    s = CrankToothSensor(period=0.01, timer_resolution=1e-7, average_teeth=30)
    base = 1e-4
    seg = []
    for k in range(round(0.4 / base) + 1):
        t = k * base
        s.sample(t, w0 + amp * math.sin(2 * math.pi * f * t))
        if k % 100 == 0 and t > 0.1:
            seg.append(s.segment_speed(t))
    per_tooth = np.array([v for _, v in s.tooth_speeds])
    ripple = 0.5 * (per_tooth.max() - per_tooth.min())
    # a tooth (6 deg) at 157 rad/s takes 0.67 ms: the per-tooth speed follows the ripple
    assert ripple == pytest.approx(amp, rel=0.1)
    # 180 deg = one firing period: the segment speed averages it out
    assert 0.5 * (max(seg) - min(seg)) < 0.05 * amp
    assert np.mean(seg) == pytest.approx(w0, rel=1e-3)


def test_default_sensor_set_from_the_data_file() -> None:
    s = SensorSet.from_parameters({})
    assert set(s.sensors) == set(CHANNELS)
    assert s.base_dt == pytest.approx(0.01)
    assert isinstance(s.sensors["engine_speed"], CrankToothSensor)
    assert "vehicle.v" in s.provides
    assert "engine.idle_integral" in s.provides
    # the vehicle speed's effective std: 0.05 km/h noise and 0.01 km/h quantum
    std = math.sqrt((0.05 / 3.6) ** 2 + (0.01 / 3.6) ** 2 / 12)
    assert s.measurement_std["vehicle.v"] == pytest.approx(std)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"sensors.speed_noise": 1.0}, "unknown key 'sensors.speed_noise'"),
        ({"sensors.crank_teeth": 59.5}, "sensors.crank_teeth = 59.5: expected a whole number"),
        ({"sensors.vehicle_speed_noise": -1.0}, "sensors.vehicle_speed_noise"),
        ({"sensors.crank_missing": 59.0}, "sensors.crank_missing = 59"),
        ({"sensors.crank_average_teeth": 61.0}, "sensors.crank_average_teeth = 61"),
    ],
)
def test_bad_configuration_is_one_clear_line(override: dict, message: str) -> None:
    with pytest.raises(ParameterError) as err:
        SensorSet.from_parameters(override)
    text = str(err.value)
    assert message in text
    assert "\n" not in text


def test_unknown_channel_is_named() -> None:
    with pytest.raises(ParameterError, match="unknown channels \\['gps'\\]"):
        SensorSet.from_parameters({}, channels=("gps",))
