"""Fast representative of ``test_long_run.py`` (slow: 120 s of UDDS under the throttle MPC).

The same three checks on UDDS 15-45 s, the idle, the first pull-away and its cruise.
"""

from __future__ import annotations

import pytest

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop

pytestmark = pytest.mark.integration


def test_throttle_mpc_30s_udds_without_crash():
    run = run_closed_loop("throttle-mpc", load_cycle("udds").segment(15, 30))
    assert run.kpis.fallbacks == 0
    assert run.kpis.speed_rms_error_kmh < 1.0
    assert run.kpis.solve_ms["p99"] < 100.0  # below the sample period
