"""A grade estimate reaches the MPCs through one method (:class:`GradeEstimateInput`)."""

from __future__ import annotations

import numpy as np

from ptctrl.controllers import BaselineController
from ptctrl.mpc.quasi_static import cached_model
from ptctrl.mpc.sensor_feedback import GradeEstimateInput, announce_grade
from ptctrl.mpc.shift_mpc import PreviewCosts, ShiftMpc
from ptctrl.mpc.throttle_mpc import ThrottleMpc


def test_the_mpcs_take_a_grade_estimate_and_the_baseline_does_not() -> None:
    assert issubclass(ThrottleMpc, GradeEstimateInput)
    assert issubclass(ShiftMpc, GradeEstimateInput)
    assert not issubclass(BaselineController, GradeEstimateInput)


def test_preview_follows_a_grade_estimate_beyond_its_tolerance() -> None:
    preview = PreviewCosts(cached_model({}), 1.0, 0.0)
    speeds = np.linspace(8.0, 14.0, 7)  # a gentle acceleration, every gear state costed
    flat, _ = preview(0.0, speeds)
    preview.set_grade(1e-3)  # an estimate's sample-to-sample wander: the rows stay
    assert preview.grade == 0.0
    np.testing.assert_array_equal(preview(0.0, speeds)[0], flat)
    preview.set_grade(0.04)  # 4 % uphill: recomputed, and the climb costs fuel
    assert preview.grade == 0.04
    hill, _ = preview(0.0, speeds)
    both = np.isfinite(flat) & np.isfinite(hill)
    assert both[1:].any()
    assert np.all(hill[1:][both[1:]] > flat[1:][both[1:]])


def test_announce_grade_leaves_a_controller_without_a_preview_alone() -> None:
    class Reactive:  # reacts to the speed error only
        grade = 0.0

    c = Reactive()
    announce_grade(c, 0.05)
    assert c.grade == 0.0
