"""Throttle MPC over 120 s of UDDS on the MVEM plant: no crash, no fallback."""

from __future__ import annotations

import pytest

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop


@pytest.mark.slow
def test_throttle_mpc_120s_udds_without_crash():
    run = run_closed_loop("throttle-mpc", load_cycle("udds").segment(0, 120))
    assert run.kpis.fallbacks == 0
    assert run.kpis.speed_rms_error_kmh < 1.0
    assert run.kpis.solve_ms["p99"] < 100.0  # below the sample period
