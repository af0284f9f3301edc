"""The control model against the full hybrid plant along a closed-loop run."""

from __future__ import annotations

import pytest

from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.evaluation.validation import compare_with_plant

pytestmark = pytest.mark.integration


def test_model_predicts_the_plant_over_the_horizon():
    run = run_closed_loop("baseline", load_cycle("udds").segment(0, 60))
    err = compare_with_plant(run, steps=(1, 10, 20), stride=3)
    assert min(err.windows) > 50
    one, _, twenty = err.speed_kmh
    assert one < 0.02  # km/h after one sample
    assert twenty < 0.5  # km/h after the 2 s horizon
    assert max(err.engine_rpm) < 60.0
    assert max(err.fuel_percent) < 12.0  # window fuel, RMS over the windows
