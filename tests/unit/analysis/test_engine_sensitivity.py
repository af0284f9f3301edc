"""Forward sensitivities to bore and stroke (thesis §4.5) against finite differences."""

import numpy as np
import pytest

from ptctrl.analysis.engine_sensitivity import OUTPUTS, PARAMETERS, geometry_sensitivity


@pytest.fixture(scope="module")
def result():
    return geometry_sensitivity(points=120)


def test_forward_sensitivities_equal_finite_differences(result):
    for out in OUTPUTS:
        for par in PARAMETERS:
            assert result.max_relative_error[out, par] < 0.01, (out, par)


def test_a_bigger_cylinder_has_a_lower_pressure_at_spark(result):
    # same trapped mass in a larger volume (thesis Fig. 4.58)
    for par in PARAMETERS:
        assert result.sensitivity["p", par][0] < 0
    assert np.degrees(result.theta[0]) == pytest.approx(-30.0)  # the window starts at spark


def test_figures(result):
    figs = result.plot()
    assert set(figs) == {f"sensitivity_{o}" for o in OUTPUTS}
    assert result.variations_plot() is not None
