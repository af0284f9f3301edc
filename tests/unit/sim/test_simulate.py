"""Simulation against analytic solutions and conservation laws."""

import numpy as np
import pytest

from ptctrl.errors import SimulationError
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import IdealGear, Inertia, TorqueSource
from ptctrl.sim import SolverOptions, simulate

TIGHT = SolverOptions(rtol=1e-11, atol=1e-12)


def _crossing_times(t, y, level):
    i = np.where((y[:-1] < level) & (y[1:] >= level))[0]
    return t[i] - (y[i] - level) * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def test_two_inertia_natural_frequency_and_energy(two_mass_shaft):
    plant, params = two_mass_shaft()
    j1, j2, c = 0.5, 2.0, 1000.0
    omega = np.sqrt(c * (j1 + j2) / (j1 * j2))
    period = 2 * np.pi / omega
    res = simulate(
        plant, params, {"T.tau": 0.0}, 10 * period, x0={"J1.w": 1.0}, dt=period / 200, options=TIGHT
    )
    # J1.w oscillates about the common speed J1/(J1+J2) = 0.2 rad/s
    crossings = _crossings = _crossing_times(res.t, res["J1.w"], 0.2)
    measured = np.mean(np.diff(crossings))
    assert len(_crossings) >= 9
    assert measured == pytest.approx(period, rel=5e-3)
    energy = res.energy[:, 0] + res.energy[:, 1]
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-6


def test_damped_shaft_dissipates_what_it_declares(two_mass_shaft):
    plant, params = two_mass_shaft(damping=5.0)
    res = simulate(plant, params, {"T.tau": 0.0}, 0.5, x0={"J1.w": 1.0}, dt=1e-4, options=TIGHT)
    stored = res.energy[:, 0] + res.energy[:, 1]
    dissipated = np.concatenate(
        [[0.0], np.cumsum(0.5 * (res.energy[1:, 2] + res.energy[:-1, 2]) * np.diff(res.t))]
    )
    residual = (stored + dissipated - stored[0]) / stored[0]
    assert np.max(np.abs(residual)) < 1e-4  # trapezoidal quadrature error at dt = 1e-4 s


def test_gear_acceleration_without_hand_lumping():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, gear, j2 = b.add(Inertia("J1")), b.add(IdealGear("gear")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, gear.flange_a)
    b.connect(gear.flange_b, j2.flange_a)
    plant = b.build()
    J1, J2, n, T = 0.1, 2.5, 3.5, 12.0
    res = simulate(
        plant, {"J1.J": J1, "J2.J": J2, "gear.ratio": n}, {"T.tau": T}, 1.0, dt=0.1, options=TIGHT
    )
    accel = np.diff(res["J1.w"]) / np.diff(res.t)
    np.testing.assert_allclose(accel, T / (J1 + J2 / n**2), rtol=1e-9)
    np.testing.assert_allclose(res["J2.w"], res["J1.w"] / n, rtol=1e-12)


def test_missing_and_unknown_inputs_are_named(two_mass_shaft):
    plant, params = two_mass_shaft()
    with pytest.raises(SimulationError, match=r"no value given for inputs \['T\.tau'\]"):
        simulate(plant, params, {}, 1.0)
    with pytest.raises(SimulationError, match=r"unknown inputs \['T\.torque'\]"):
        simulate(plant, params, {"T.tau": 0.0, "T.torque": 1.0}, 1.0)


def test_non_finite_input_reports_time(two_mass_shaft):
    plant, params = two_mass_shaft()
    with pytest.raises(SimulationError, match=r"input 'T\.tau' is nan at t = 0\.5"):
        simulate(plant, params, {"T.tau": lambda t: np.nan if t >= 0.5 else 1.0}, 1.0, dt=0.1)


def test_failing_integration_names_time_mode_and_state(two_mass_shaft):
    plant, params = two_mass_shaft()
    tight_steps = SolverOptions(max_num_steps=3)
    with pytest.raises(SimulationError, match=r"integration failed between t = 0 s.*J1\.w"):
        simulate(plant, params, {"T.tau": 1.0}, 1.0, x0={"J1.w": 1.0}, dt=0.5, options=tight_steps)


def test_result_table_and_plot(two_mass_shaft):
    plant, params = two_mass_shaft()
    res = simulate(plant, params, {"T.tau": 1.0}, 0.1, dt=0.01)
    df = res.to_dataframe()
    assert "J1.w" in df.columns
    assert df.index[-1] == pytest.approx(0.1)
    fig = res.plot(["J1.w", "shaft.tau"])
    assert len(fig.axes) == 2
    with pytest.raises(KeyError, match="did you mean"):
        res["J1.ww"]
