"""Fast multi-cycle path: dyno speed hold, mass conservation, friction, bad inputs."""

import math

import numpy as np
import pytest

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.cylinder import geometry
from ptctrl.plant.engine.cylinder.cycle_sim import CycleResolvedEngine
from ptctrl.plant.library.dynamometer import Dynamometer

W_REF = 3000 * math.pi / 30


@pytest.fixture(scope="module")
def run():
    eng = CycleResolvedEngine(jit=False)
    return eng, eng.simulate(0.3, load=Dynamometer(w_ref=W_REF), spark_advance=math.radians(25))


def test_dyno_holds_the_speed_and_cycles_follow_the_firing_order(run):
    _, res = run
    late = res.t > 0.15
    assert np.mean(res["w"][late]) == pytest.approx(W_REF, abs=0.05)  # < 0.5 rpm
    assert [c.cylinder for c in res.cycles[:8]] == [1, 2, 4, 3, 1, 2, 4, 3]
    dt = np.diff([c.t_start for c in res.cycles])
    np.testing.assert_allclose(dt, math.pi / W_REF, rtol=2e-3)  # one cycle start per 180°


def test_mass_through_the_throttle_equals_the_mass_into_the_cylinders(run):
    _, res = run
    sel = res.t > 0.1
    t = res.t[sel]
    m_th = np.trapezoid(res["mdot_throttle"][sel], t)
    m_cyl = np.trapezoid(res["mdot_cylinders"][sel], t)
    assert m_th == pytest.approx(m_cyl, rel=5e-3)
    # and the cylinders draw what was latched (speed density) per cycle
    latched = sum(
        c.trapped_mass - c.fuel_mass for c in res.cycles if 0.1 < c.t_start < t[-1] - 0.02
    )
    n = sum(1 for c in res.cycles if 0.1 < c.t_start < t[-1] - 0.02)
    assert m_cyl / (t[-1] - t[0]) == pytest.approx(
        latched / n * 4 * W_REF / (4 * math.pi), rel=0.02
    )


def test_wot_figures_at_3000_rpm(run):
    eng, res = run
    V_tot = 4 * float(geometry.displaced_volume(eng.values["bore"], eng.values["stroke"]))
    late = res.t > 0.15
    bmep = np.mean(res["torque_brake"][late]) * 4 * math.pi / V_tot
    fmep = np.mean(res["torque_friction"][late]) * 4 * math.pi / V_tot
    assert 9e5 < bmep < 13e5
    assert 1.0e5 < fmep < 1.5e5  # notes: total FMEP at 3000 rpm typically 1.0-1.5 bar
    # the brake torque pulsates at multiples of the firing frequency 2·n/60 (second order):
    # gas and inertia torques of the 1-2-4-3 four repeat every 180°, odd orders cancel
    n = 20 * 60  # the last 20 windows of 180° (60 steps each): whole firing periods
    tb = res["torque_brake"][-n:] - np.mean(res["torque_brake"][-n:])
    spec = np.abs(np.fft.rfft(tb)) ** 2
    freq = np.fft.rfftfreq(n, d=np.mean(np.diff(res.t[-n:])))
    f_fire = 2 * W_REF / (2 * math.pi)
    order = freq / f_fire
    firing = np.abs(order - np.round(order)) < 0.1
    assert spec[~firing].sum() < 1e-3 * spec[firing].sum()


def test_bad_inputs():
    with pytest.raises(ParameterError, match="unknown engine parameter"):
        CycleResolvedEngine({"engine.no_such": 1.0}, jit=False)
    with pytest.raises(ParameterError, match="bore"):
        CycleResolvedEngine({"bore": -1.0}, jit=False)
    eng = CycleResolvedEngine(jit=False)
    with pytest.raises(ParameterError, match="t_final"):
        eng.simulate(0.0)
    with pytest.raises(ParameterError, match="initial speed"):
        eng.simulate(0.1, load=None, w0=0.0)
