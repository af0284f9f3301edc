"""State transfer between modes (Plant.project_state)."""

import numpy as np
import pytest

from ptctrl.examples import clutch_engagement
from ptctrl.powertrain import build_powertrain, default_parameters


def test_a_locked_converter_that_starts_to_slip_keeps_pump_and_turbine_speed_equal():
    # the driveline's kinetic metric spans a pump's inertia and a car's mass (~1e8): its
    # projection alone leaves w_p - w_t ~ 1e-8 rad/s, beyond the guards' tolerance, and
    # the lock-up clutch chattered on the DP replay of UDDS at 1215.7 s
    plant = build_powertrain("mvem")
    p = plant.parameter_vector(default_parameters("mvem"))
    base = {**plant.default_modes(), "gearbox.gear": "4", "converter.stator": "free"}
    locked = plant.dae({**base, "converter.lockup": "locked"})
    i_p, i_t = plant.state_names.index("converter.w_p"), plant.state_names.index("converter.w_t")
    rng = np.random.default_rng(3)
    for target in ("slip_forward", "slip_backward"):
        slipping = plant.dae({**base, "converter.lockup": target})
        for _ in range(20):
            x = rng.uniform(0.5, 1.5, len(locked.x_names)) * 100.0
            x_full = np.array(locked.expand(x, p)).ravel()
            assert x_full[i_p] == x_full[i_t]
            moved = plant.project_state(x_full, slipping, p)
            after = np.array(slipping.expand(moved, p)).ravel()
            assert after[i_p] == after[i_t]
            np.testing.assert_array_equal(after, x_full)


def test_an_inconsistent_state_is_projected_conserving_momentum():
    ex = clutch_engagement()  # J1 0.4 and J2 1.2 kg·m² through a friction clutch
    plant = ex.plant
    p = plant.parameter_vector(ex.params)
    stuck = plant.dae({"clutch.state": "stuck"})
    x_full = plant.full_state({"J1.w": 100.0, "J2.w": 20.0})
    (w,) = plant.project_state(x_full, stuck, p)
    assert w == pytest.approx((0.4 * 100.0 + 1.2 * 20.0) / 1.6, rel=1e-12)
