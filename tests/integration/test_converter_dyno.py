"""Converter dynamometer bench (thesis §3.1.2): forward to reverse flow on the trajectory.

The default scenario of :func:`ptctrl.examples.converter_dynamometer`: pump shaft torque
120 N·m then a ramp to −180 N·m, turbine loaded with −200 N·m, hand-over to turbine speed
control (→ 350 rad/s) at t = 10 s. A second scenario steps the pump torque from 120 to
−180 N·m within 20 ms and ramps the turbine speed in 0.3 s (the stator frees, re-locks
and frees again; the pump is briefly driven backwards).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ptctrl.examples import Example, converter_dynamometer
from ptctrl.examples.converter_dyno import DynamometerExample
from ptctrl.sim import SimulationResult
from ptctrl.study import tc_dyno
from ptctrl.study.base import StudyContext

pytestmark = pytest.mark.integration

DT = 0.01
T_SWITCH, PUMP_RAMP = 10.0, 3.0
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench() -> tuple[DynamometerExample, SimulationResult]:
    example = converter_dynamometer()
    return example, example.simulate(DT)


@pytest.fixture(scope="module")
def step_bench() -> tuple[DynamometerExample, SimulationResult]:
    example = converter_dynamometer(pump_ramp=0.02, speed_ramp=0.3, t_final=14.0)
    return example, example.simulate(DT)


def test_example_is_an_example_with_a_schedule(bench) -> None:
    example, _ = bench
    assert isinstance(example, Example)
    assert example.plant.mode_variables["converter.stator"].values == ("locked", "free")
    assert set(example.plant.input_names) == {
        "pump_pid.reference",
        "torque_pid.reference",
        "speed_pid.reference",
    }
    [(t, modes)] = example.mode_schedule
    assert t == T_SWITCH
    assert modes == {
        "turbine_switch.select": "b",
        "speed_pid.state": "active",
        "torque_pid.state": "frozen",
    }
    gains = {k: example.params[f"pump_pid.{k}"] for k in ("kp", "ki", "kd")}
    assert gains == {"kp": 1.0, "ki": 100.0, "kd": 0.01}


def test_torque_phase_settles_at_the_trimmed_multiplication_point(bench) -> None:
    example, res = bench
    late = (res.t > 5.0) & (res.t < T_SWITCH)
    np.testing.assert_allclose(res["pump_torque.tau"][late], 120.0, atol=1e-3)
    np.testing.assert_allclose(res["turbine_torque.tau"][late], -200.0, atol=1e-3)
    assert set(res.mode("converter.stator")[late]) == {"locked"}
    for key in ("w_p", "w_t", "Q"):
        last = res[f"converter.{key}"][late][-1]
        assert last == pytest.approx(example.handover[key], rel=1e-6)
    sr = res["converter.w_t"][late] / res["converter.w_p"][late]
    assert 0.35 < sr.min() <= sr.max() < 0.5


def test_handover_to_speed_control_is_bumpless(bench) -> None:
    _, res = bench
    before, after = np.flatnonzero(res.t == T_SWITCH)  # recorded before and after
    assert res.modes[before]["turbine_switch.select"] == "a"
    assert res.modes[after]["turbine_switch.select"] == "b"
    assert res.modes[after]["speed_pid.state"] == "active"
    assert res["turbine_dyno.i"][after] == pytest.approx(res["turbine_dyno.i"][before], abs=1e-3)
    frozen = res.t > T_SWITCH
    held = res["torque_pid.integral"][after]
    np.testing.assert_allclose(res["torque_pid.integral"][frozen], held, rtol=1e-14)


def test_flow_reverses_once_and_continuously(bench) -> None:
    example, res = bench
    t, q = res.t, res["converter.Q"]
    reversals = tc_dyno.flow_reversals(t, q)
    assert [r["direction"] for r in reversals] == ["forward->reverse"]
    [rev] = reversals
    assert T_SWITCH < rev["t"] < T_SWITCH + 2.0  # the thesis: about 11 s
    assert np.all(q[(t > 0.0) & (t < rev["t"])] > 0.0)
    assert np.all(q[t > rev["t"]] < 0.0)

    # continuity: the step across the crossing is what the model's own flow rate allows
    rates = np.abs(tc_dyno.state_rates(example.plant, example.params, res, ["converter.Q"]))
    rates = rates[:, 0]
    assert np.all(np.isfinite(rates))
    i = int(rev["index"])
    step = t[i + 1] - t[i]
    bound = 1.5 * rates[i - 1 : i + 3].max() * step
    assert abs(q[i + 1] - q[i]) <= bound
    assert bound < 0.02 * np.abs(q).max()  # a jump to reverse flow would not pass
    dq = np.abs(np.diff(q))
    assert dq.max() <= 1.5 * rates.max() * np.diff(t).max()


def test_speed_ratio_exceeds_one_in_reverse_flow(bench) -> None:
    _, res = bench
    sr = res["converter.w_t"] / np.where(res["converter.w_p"] > 1.0, res["converter.w_p"], np.nan)
    reverse = res["converter.Q"] < 0.0
    assert np.all(sr[reverse] > 1.0)
    assert 1.3 < np.nanmax(sr[res.t >= T_SWITCH]) < 2.0
    assert 1.3 < sr[-1] < 2.0


def test_turbine_shaft_drives_the_pump_in_reverse_flow(bench) -> None:
    _, res = bench
    t = res.t
    p_pump = res["pump_torque.tau"] * res["converter.w_p"]
    p_turbine = res["turbine_torque.tau"] * res["converter.w_t"]
    reverse = res["converter.Q"] < 0.0
    settled = reverse & (t >= T_SWITCH + PUMP_RAMP)
    assert settled.sum() > 500
    assert np.all(p_turbine[settled] > 0.0)  # power into the converter at the turbine
    assert np.all(p_pump[settled] < 0.0)  # power out of the converter at the pump
    e = tc_dyno.energy_numbers(res)
    assert e["reverse_turbine_shaft_in"] > -e["reverse_pump_shaft_in"] > 0.0
    # in forward flow the roles are the other way round
    forward = (t > 2.0) & (t < T_SWITCH)
    assert np.all(p_pump[forward] > 0.0)
    assert np.all(p_turbine[forward] < 0.0)


@pytest.mark.parametrize("scenario", ["bench", "step_bench"])
def test_stator_never_turns_backwards(scenario: str, request: pytest.FixtureRequest) -> None:
    _, res = request.getfixturevalue(scenario)
    w_s, tau_s = res["converter.w_s"], res["converter.tau_s"]
    assert w_s.min() >= -1e-9
    locked = res.mode("converter.stator") == "locked"
    np.testing.assert_array_equal(w_s[locked], 0.0)
    assert tau_s[locked].min() >= -1e-6  # the clutch only ever holds it against reversing
    frees = [e for e in res.events if e.path == "converter.stator" and e.after == "free"]
    assert any(e.t > T_SWITCH for e in frees)
    if scenario == "step_bench":  # w_s came back to zero and the clutch caught it
        relocks = [e for e in res.events if e.path == "converter.stator" and e.after == "locked"]
        assert any(T_SWITCH < e.t < T_SWITCH + 1.0 for e in relocks)
        assert len(tc_dyno.flow_reversals(res.t, res["converter.Q"])) == 1


def test_energy_balance_closes(bench) -> None:
    """∫ supplied (drives) = Δ(kinetic + potential) + ∫ dissipated, and for the converter
    alone ∫(τ_p w_p + τ_t w_t) = Δ kinetic(converter) + ∫ P_loss, to 1e-3 of the
    throughput ∫(|τ_p w_p| + |τ_t w_t|)."""
    _, res = bench
    t, e = res.t, res.energy
    supplied = np.trapezoid(e[:, 3], t)
    dissipated = np.trapezoid(e[:, 2], t)
    stored = e[:, 0] + e[:, 1]
    throughput = np.trapezoid(
        np.abs(res["pump_torque.tau"] * res["converter.w_p"])
        + np.abs(res["turbine_torque.tau"] * res["converter.w_t"]),
        t,
    )
    assert throughput > 1e6
    residual = supplied - (stored[-1] - stored[0]) - dissipated
    assert abs(residual) < 1e-3 * throughput
    numbers = tc_dyno.energy_numbers(res)
    assert numbers["residual"] == pytest.approx(residual, rel=1e-9, abs=1e-6)
    assert abs(numbers["converter_relative_residual"]) < 1e-3


def test_study_writes_figures_data_and_summary(tmp_path: Path) -> None:
    out = tc_dyno.STUDY.run(StudyContext(out=tmp_path, quick=True, progress=lambda _m: None))
    names = {p.name for p in out.files}
    assert {
        "torques.png",
        "speeds.png",
        "flow.png",
        "stator.png",
        "power.png",
        "trajectory.csv",
        "summary.json",
    } <= names
    assert all(p.stat().st_size > 0 for p in out.files)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert T_SWITCH < summary["t_flow_reversal_s"] < T_SWITCH + 2.0
    assert summary["flow_sign_changes"] == 1
    assert summary["max_speed_ratio"] > 1.3
    assert summary["min_stator_speed_rad_s"] >= -1e-9
    assert summary["scenario"]["gains"]["pump_pid.ki"] == 100.0
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"time", "converter.Q", "speed_ratio", "converter.stator"} <= set(header)


def test_study_applies_parameter_overrides(tmp_path: Path) -> None:
    params = {"converter.A": 0.0105, "speed_pid.kp": 8.0}
    out = tc_dyno.STUDY.run(
        StudyContext(out=tmp_path, quick=True, params=params, progress=lambda _m: None)
    )
    assert out.summary["scenario"]["parameters"]["converter.A"] == 0.0105
    assert out.summary["scenario"]["gains"]["speed_pid.kp"] == 8.0
    assert out.summary["flow_sign_changes"] == 1


def test_study_script_runs(tmp_path: Path) -> None:
    try:  # the catalogue of ptctrl.study lists every study module
        from ptctrl.study import all_studies

        all_studies()
    except ImportError as exc:
        pytest.skip(f"study catalogue not importable: {exc}")
    proc = subprocess.run(
        [sys.executable, str(REPO / "studies" / "tc_dyno.py"), "--out", str(tmp_path), "--quick"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "summary.json").exists()


@pytest.mark.slow
def test_finer_grid_converges(bench) -> None:
    """Halving the output (reference-hold) interval: the same reversal, and the energy
    residual, dominated by the sampled reference steps, falls with the step."""
    example, coarse = bench
    fine = example.simulate(DT / 2)
    t_coarse = tc_dyno.flow_reversals(coarse.t, coarse["converter.Q"])[0]["t"]
    t_fine = tc_dyno.flow_reversals(fine.t, fine["converter.Q"])[0]["t"]
    assert t_fine == pytest.approx(t_coarse, abs=0.02)
    r_coarse = abs(tc_dyno.energy_numbers(coarse)["relative_residual"])
    r_fine = abs(tc_dyno.energy_numbers(fine)["relative_residual"])
    assert r_fine < 0.7 * r_coarse
    assert r_fine < 2e-4


def test_coarser_grid_converges_towards_the_reference(bench) -> None:
    """Fast representative of :func:`test_finer_grid_converges` (slow): doubling the
    output interval instead of halving it, the same reversal and a larger residual."""
    example, reference = bench
    coarser = example.simulate(2 * DT)
    t_ref = tc_dyno.flow_reversals(reference.t, reference["converter.Q"])[0]["t"]
    t_coarser = tc_dyno.flow_reversals(coarser.t, coarser["converter.Q"])[0]["t"]
    assert t_coarser == pytest.approx(t_ref, abs=0.02)
    r_ref = abs(tc_dyno.energy_numbers(reference)["relative_residual"])
    r_coarser = abs(tc_dyno.energy_numbers(coarser)["relative_residual"])
    assert r_ref < 0.7 * r_coarser
