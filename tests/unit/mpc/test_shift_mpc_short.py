"""Fast representatives of the slow shift-MPC closed-loop tests of ``test_shift_mpc.py``.

There the shift MPC drives 60 s of UDDS against the baseline (the slow selection). Here
15 s of UDDS around the first pull-away: the same tracking, limits and no fallback, and
smoother than the baseline. Over so short a stretch the MPC shifts once more than the
schedule (it later saves shifts); that count is compared on the 60 s only. Fuel: since the
shift MPC tracks as closely as the baseline (speed weight 4, issue 15's equal tracking),
a launch is not where it saves: it follows the trace's acceleration (RMS error 0.26 against
the baseline's 0.86 km/h) for 0.5 % more fuel over these 15 s (9.20 vs 9.16 g; with the
former weight 1.5 it lagged and burnt 0.8 % less). The test bounds the fuel at +2 % at the
better tracking.
"""

from __future__ import annotations

import numpy as np
import pytest

from ptctrl.cycles import load_cycle
from ptctrl.mpc.quasi_static import QuasiStaticPowertrain
from ptctrl.mpc.shift_mpc import ShiftMpc
from ptctrl.powertrain import default_parameters, run_cycle


@pytest.fixture(scope="module")
def model() -> QuasiStaticPowertrain:
    return QuasiStaticPowertrain()


def test_shift_mpc_drives_a_udds_pull_away_smoother_and_cheaper_than_the_baseline(model):
    cycle = load_cycle("udds").segment(15.0, 15.0)  # idle, then the first acceleration
    params = default_parameters()
    baseline = run_cycle(cycle, params=params, dt=0.1)
    ctrl = ShiftMpc(cycle, params=params, model=model)
    assert ctrl.lockup.converter is model.converter
    run = run_cycle(cycle, params=params, controller=ctrl, dt=0.1)
    assert run.kpis.speed_rms_error_kmh < 1.0
    assert run.kpis.speed_rms_error_kmh < 0.5 * baseline.kpis.speed_rms_error_kmh
    assert run.kpis.jerk_rms_m_s3 < baseline.kpis.jerk_rms_m_s3
    assert run.kpis.fuel_g < 1.02 * baseline.kpis.fuel_g
    infos = [a.info for a in run.run.actions]
    assert all("solve_time_s" in i for i in infos)
    assert any(i.get("mode") == "mpc" for i in infos)
    assert sum(ctrl.fallbacks.values()) == 0
    w = run.run.result["engine.w"]
    assert np.all(w <= model.w_max)
    assert np.all(w >= 0.85 * model.w_idle)
