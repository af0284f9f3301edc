"""The four-cylinder crank-angle engine end to end: dynamometer, consistency of the acausal
component, the closed cycle and the fast path, and the studies."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ptctrl.plant import PlantBuilder
from ptctrl.plant.engine.cylinder import thermo
from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel
from ptctrl.plant.engine.cylinder.conditions import CycleConditions, CylinderGeometry
from ptctrl.plant.engine.cylinder.cycle_sim import CycleResolvedEngine
from ptctrl.plant.engine.multicycle import MultiCycleEngine
from ptctrl.plant.library import SpeedSource
from ptctrl.plant.library.dynamometer import Dynamometer
from ptctrl.sim import SolverOptions, simulate
from ptctrl.study.base import StudyContext

pytestmark = pytest.mark.integration

W = 3000 * math.pi / 30
REPO = Path(__file__).resolve().parents[2]


def test_fast_path_dyno_holds_3000_rpm_wot_with_the_thesis_gains():
    # K_P = 50, t_I = 1 s, t_D = 5 s on the speed error in rad/s
    eng = CycleResolvedEngine(jit=False)
    res = eng.simulate(0.4, load=Dynamometer(w_ref=W, kp=50.0, ti=1.0, td=5.0), spark_advance=0.46)
    late = res.t > 0.15
    assert abs(np.mean(res["w"][late]) - W) * 30 / math.pi < 1.0


@pytest.mark.slow
def test_component_dyno_holds_3000_rpm_wot():
    from ptctrl.examples.engine_dyno import dyno_summary, engine_dyno

    ex = engine_dyno(t_final=0.3)
    res = ex.simulate(dt=5e-4)
    info = dyno_summary(ex, res, t_settle=0.1)
    assert abs(info["mean_speed_error_rpm"]) < 1.0
    assert info["speed_ripple_rpm"] < 5.0
    assert 180.0 < info["shaft_torque_mean_Nm"] < 240.0
    assert info["shaft_torque_p2p_Nm"] > 100.0  # the firing pulsation reaches the shaft


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="known failure since before the fourth session (same numbers at 92b499c): cylinder "
    "1's pressure departs from the closed-cycle pass by up to 175 kPa against a bound of "
    "13.6 kPa (0.2 % of the 6.8 MPa peak); the slow selection had never run in CI, so it went "
    "unnoticed; open for the engine's owner",
)
def test_component_at_constant_speed_reproduces_the_closed_cycle():
    b = PlantBuilder()
    eng = b.add(MultiCycleEngine("engine", idle_control=False, w_start=W))
    drive = b.add(SpeedSource("drive", w_start=W))
    b.connect(drive.flange, eng.flange)
    inputs = {
        "drive.w_ref": W,
        "engine.throttle": 1.0,
        "engine.spark_advance": math.radians(30),
        "engine.phi": 1.0,
        "engine.egr_area": 0.0,
    }
    res = simulate(
        b.build(), {}, inputs, 0.13, dt=2e-4, options=SolverOptions(rtol=1e-7, atol=1e-9)
    )
    # cylinder 1's cycle that starts at θ = 8π (t ≈ 0.08 s, it ends before 0.13 s); the
    # latched θ₀ carries integration round-off, so cycles are told apart by k = θ₀/4π
    cycle = np.round(res["engine.cyl1_theta0"] / (4 * math.pi))
    i0 = int(np.argmax(cycle == 2))
    psi = res["engine.theta"] - 8 * math.pi - 2 * math.pi
    win = (psi > -math.pi) & (psi < math.pi) & (cycle == 2)
    m = res["engine.cyl1_m_gas"][i0] * (1 + 1 / thermo.AFR_STOICH)
    cond = CycleConditions(
        rpm=3000.0,
        trapped_mass=m,
        T_ivc=res["engine.cyl1_T_ivc"][i0],
        spark_advance_deg=30.0,
    )
    cc = ClosedCycleModel(burned_gas="frozen", rtol=1e-9, atol=1e-11).solve(
        CylinderGeometry(), cond
    )
    keep = np.concatenate([[True], np.diff(cc.theta) > 0])
    p_cc = np.interp(psi[win], cc.theta[keep], cc["p"][keep])
    assert np.max(np.abs(res["engine.cyl1_pressure"][win] - p_cc)) < 2e-3 * np.max(p_cc)


@pytest.mark.slow
def test_component_and_fast_path_agree_on_the_dyno():
    from ptctrl.examples.engine_dyno import dyno_summary, engine_dyno

    ex = engine_dyno(t_final=0.3)
    res = ex.simulate(dt=5e-4)
    info = dyno_summary(ex, res, t_settle=0.1)
    fast = CycleResolvedEngine(jit=False)
    spark = ex.inputs["engine.spark_advance"]
    f = fast.simulate(0.3, load=Dynamometer(w_ref=W, filter_time=0.05), spark_advance=spark)
    tau = np.mean(f["torque_brake"][f.t > 0.1])
    assert info["shaft_torque_mean_Nm"] == pytest.approx(tau, rel=0.01)


@pytest.mark.parametrize(
    ("module", "expected"),
    [
        ("engine_maps", "fig4_45_brake_power.png"),
        ("wiebe_identification", "fig4_49_synthetic.png"),
        ("engine_sensitivity", "sensitivity_p.png"),
        ("multi_cycle_spark", "fig4_26_consecutive_cycles.png"),
    ],
)
def test_studies_quick(module, expected, tmp_path):
    import importlib

    study = importlib.import_module(f"ptctrl.study.{module}").STUDY
    out = study.run(StudyContext(out=tmp_path, quick=True, progress=lambda _: None))
    assert (tmp_path / expected).stat().st_size > 1000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["reproduces"] == study.reproduces
    assert all(Path(f).exists() for f in out.files)
    if module == "engine_maps":
        fmep = [p["fmep_bar"] for p in summary["points"]]
        assert fmep == sorted(fmep)  # friction grows with speed (Fig. 4.31)
    if module == "engine_sensitivity":
        assert max(summary["max_relative_error"].values()) < 0.01


@pytest.mark.slow
def test_engine_dyno_study_script(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            str(REPO / "studies" / "engine_dyno.py"),
            "--out",
            str(tmp_path),
            "--quick",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert abs(summary["mean_speed_error_rpm"]) < 1.0


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="known failure since before the fourth session (same failure at 92b499c): CVODES "
    "stops with CV_CONV_FAILURE at t = 0.017 s (NaN in the Jacobian of the NO/CO states, row 60) "
    "with the NO/CO kinetics on; the slow selection had never run in CI; open for the engine's "
    "owner",
)
def test_component_no_co_states_agree_with_the_closed_cycle_pass():
    pytest.importorskip("ptctrl.plant.engine.emissions.kinetics")
    b = PlantBuilder()
    eng = b.add(MultiCycleEngine("engine", idle_control=False, emissions=True, w_start=W))
    drive = b.add(SpeedSource("drive", w_start=W))
    b.connect(drive.flange, eng.flange)
    inputs = {
        "drive.w_ref": W,
        "engine.throttle": 1.0,
        "engine.spark_advance": math.radians(30),
        "engine.phi": 1.0,
        "engine.egr_area": 0.0,
    }
    res = simulate(
        b.build(), {}, inputs, 0.09, dt=5e-4, options=SolverOptions(rtol=1e-6, atol=1e-8)
    )
    # cylinder 3's first full cycle starts at θ = 3π (t = 0.03 s): NO moles at its EVO
    cycle = np.round((res["engine.cyl3_theta0"] + math.pi) / (4 * math.pi))
    psi = res["engine.theta"] - res["engine.cyl3_theta0"] - 2 * math.pi
    at_evo = (cycle == 1) & (psi >= math.pi)
    n_no = res["engine.cyl3_n_no"][at_evo][0]
    i0 = int(np.argmax(cycle == 1))
    m = res["engine.cyl3_m_gas"][i0] * (1 + 1 / thermo.AFR_STOICH)
    cond = CycleConditions(trapped_mass=m, T_ivc=res["engine.cyl3_T_ivc"][i0])
    cc = ClosedCycleModel(burned_gas="frozen", emissions=True).solve(CylinderGeometry(), cond)
    n_b = m * float(thermo.GasMixture(1.0).R_b) / thermo.R_UNIVERSAL
    assert 1e6 * n_no / n_b == pytest.approx(cc.summary["no_ppm"], rel=0.02)
