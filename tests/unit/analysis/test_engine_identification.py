"""Wiebe identification (thesis §4.4): recover known parameters from a noisy curve."""

import math

import numpy as np
import pytest

from ptctrl.analysis.engine_identification import identify_wiebe, synthetic_mfb
from ptctrl.errors import ParameterError

THETA = np.radians(np.linspace(-30.0, 60.0, 121))
SOC = math.radians(-30.0)


@pytest.mark.parametrize("homotopy", [False, True])
@pytest.mark.parametrize(("a", "m"), [(5.0, 2.0), (2.2248, 2.1169), (3.5, 1.2)])
def test_recovers_a_and_m_within_2_percent(a, m, homotopy):
    x = synthetic_mfb(THETA, a=a, m=m, theta0=SOC, noise=0.01, seed=3)
    fit = identify_wiebe(THETA, x, homotopy=homotopy, fixed={"theta0": SOC})  # start a = m = 1
    assert fit.values["a"] == pytest.approx(a, rel=0.02)
    assert fit.values["m"] == pytest.approx(m, rel=0.02)
    assert fit.rms == pytest.approx(0.01, rel=0.2)  # the fit leaves the noise
    if homotopy:
        assert [h["s"] for h in fit.history] == [1.0, 0.75, 0.5, 0.25, 0.0]


def test_duration_with_a_fixed_and_the_start_angle():
    x = synthetic_mfb(THETA, a=5.0, m=2.0, duration=math.radians(55), theta0=SOC, seed=4)
    fit = identify_wiebe(THETA, x, identify=("m", "duration"), fixed={"a": 5.0, "theta0": SOC})
    assert math.degrees(fit.values["duration"]) == pytest.approx(55.0, rel=0.02)
    fit = identify_wiebe(
        THETA, x, identify=("a", "m", "theta0"), fixed={"duration": math.radians(55)}
    )
    assert math.degrees(fit.values["theta0"]) == pytest.approx(-30.0, abs=1.0)


def test_homotopy_reaches_the_plain_optimum():
    x = synthetic_mfb(THETA, a=4.0, m=1.5, theta0=SOC, seed=5)
    plain = identify_wiebe(THETA, x, fixed={"theta0": SOC})
    hom = identify_wiebe(THETA, x, homotopy=True, fixed={"theta0": SOC})
    assert hom.values["a"] == pytest.approx(plain.values["a"], rel=1e-6)
    assert hom.values["m"] == pytest.approx(plain.values["m"], rel=1e-6)


def test_unidentifiable_and_bad_inputs():
    x = synthetic_mfb(THETA, seed=6)
    with pytest.raises(ParameterError, match="cannot be identified together"):
        identify_wiebe(THETA, x, identify=("a", "m", "duration"))
    with pytest.raises(ParameterError, match="identify must name"):
        identify_wiebe(THETA, x, identify=("b",))
    with pytest.raises(ParameterError, match="increase strictly"):
        identify_wiebe(THETA[::-1], x)
