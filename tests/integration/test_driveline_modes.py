"""Driveline vibration analysis (issue 7 item 5, thesis §6.2): cruise trims per gear with the
lock-up open and locked, shuffle mode, two-inertia estimate, the open converter's damping,
linear vs nonlinear responses, and ``ptctrl report driveline``."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from ptctrl.analysis.converter_validation import sine_sweep_point, step_check
from ptctrl.analysis.driveline_modes import (
    ACCELERATION,
    CRUISE_SPEEDS_KMH,
    ENGINE_TORQUE,
    GEARS,
    cruise_modes,
    cruise_operating_point,
    driveline_modes,
    driveline_parameters,
    driveline_plant,
)
from ptctrl.cli.main import main
from ptctrl.errors import PtctrlError
from ptctrl.linearize import find_operating_point
from ptctrl.powertrain import build_powertrain

pytestmark = pytest.mark.integration

#: "Lightly damped": underdamped enough that a tip-in overshoots visibly. ζ < 0.5 means more
#: than 16 % overshoot of a second-order step; the locked shuffle here has ζ = 0.19 (first
#: gear) to 0.41 (fourth), its damping mostly the tire's slip.
LIGHT = 0.5
#: "Well damped": ζ ≥ 0.7, at most 4.6 % overshoot (the usual design bound).
WELL = 0.7


@pytest.fixture(scope="module")
def plant():
    return driveline_plant()


@pytest.fixture(scope="module")
def analysis(plant):
    return driveline_modes(plant=plant)


def test_cruise_points_are_steady_consistent_and_plausible(analysis, plant):
    for (gear, lockup), case in analysis.cases.items():
        op = case.operating_point
        assert op.residual <= 1e-6
        assert op["vehicle.v"] * 3.6 == pytest.approx(CRUISE_SPEEDS_KMH[gear], abs=1e-9)
        assert 1000.0 < op["engine.w"] * 30 / np.pi < 3000.0  # plausible cruise engine speed
        assert 0.0 < op["engine.throttle"] < 0.5  # part load holds a flat-road cruise
        assert op["engine.spark_advance"] == pytest.approx(op["engine.spark_mbt"], abs=1e-6)
        assert op["engine.torque_brake"] > 0.0  # the engine drives
        assert op[ENGINE_TORQUE] == 0.0
        assert op.modes == cruise_modes(gear, lockup, op.modes["converter.stator"])
        # the free stator turns forwards with the fluid; every guard of the hybrid plant holds
        assert op.modes["converter.stator"] == "free"
        assert op["converter.w_s"] >= 0.0
        dae = plant.dae(op.modes)
        guards = np.array(dae.guards(op.x_vector, op.z_vector, op.u_vector, op.p)).ravel()
        assert np.all(guards >= 0.0)
        w_p, w_t = op["converter.pump.w"], op["converter.turbine.w"]
        if lockup == "locked":
            assert w_t == pytest.approx(w_p, rel=1e-12)
            assert op["converter.tau_lockup"] == pytest.approx(op["engine.torque_brake"], rel=1e-6)
        else:
            assert 0.8 < w_t / w_p < 1.0  # coupling range: light load, little slip
            assert op["converter.tau_lockup"] == 0.0
        # road load balanced: drive-shaft torque = (rolling + aero) × radius
        road = (op["vehicle.F_roll"] + op["vehicle.F_aero"]) * driveline_parameters()["tire.r"]
        assert abs(op["drive_shaft.tau"]) == pytest.approx(road, rel=1e-6)


def test_analysis_plant_is_the_powertrain_with_an_engine_torque_input(analysis):
    """Same states, parameters and trim as build_powertrain's plant (disturbance at 0)."""
    reference = build_powertrain("mvem")
    mine = driveline_plant()
    assert mine.state_names == reference.state_names
    assert mine.parameter_names == reference.parameter_names
    assert set(mine.input_names) == {*reference.input_names, ENGINE_TORQUE}
    case = analysis.case("3", "locked")
    op = case.operating_point
    fix = {n: op[n] for n in op.u if n not in (ENGINE_TORQUE, "engine.throttle")}
    fix |= {"vehicle.v": op["vehicle.v"], "vehicle.s": 0.0, "vehicle.h": 0.0}
    dae = reference.dae(op.modes)
    ref = find_operating_point(
        reference,
        driveline_parameters(),
        modes=op.modes,
        fix=fix,
        free=["engine.throttle"],
        steady=[n for n in dae.x_names if n not in ("vehicle.s", "vehicle.h")],
        guess={**op.x, **op.u},
        tol=1e-6,
    )
    assert ref["engine.throttle"] == pytest.approx(op["engine.throttle"], rel=1e-9)
    assert ref["engine.w"] == pytest.approx(op["engine.w"], rel=1e-9)


def test_locked_shuffle_is_lightly_damped_between_1_and_10_hz_and_falls_toward_first(analysis):
    shuffles = [analysis.case(g, "locked").shuffle for g in GEARS]
    assert all(s is not None for s in shuffles)
    freqs = [s.frequency_hz for s in shuffles]
    zetas = [s.damping_ratio for s in shuffles]
    assert all(1.0 < f < 10.0 for f in freqs), freqs
    assert all(0.0 < z < LIGHT for z in zetas), zetas
    # ratio rises toward first gear (2.8 > 1.6 > 1.1 > 0.8) -> frequency falls
    assert freqs == sorted(freqs), freqs
    for gear, s in zip(GEARS, shuffles, strict=True):
        case = analysis.case(gear, "locked")
        # the shuffle swings the engine side against the vehicle on the drive shaft
        assert s.shaft_share > 0.3
        assert s.energy["engine.w"] > 0.3
        assert s.vehicle_share > 0.01
        # it is what the driver feels: the mode carrying the tip-in, and a resonance peak
        assert case.response_mode is s
        peak_db, peak_hz = case.resonance_db()
        assert peak_db > 2.5
        assert peak_hz == pytest.approx(s.frequency_hz, rel=0.2)


def test_locked_shuffle_matches_the_two_inertia_estimate(analysis):
    """f = √(k (J1 + J2)/(J1 J2)) with the inertias reflected to the wheel.

    With the drive-shaft stiffness alone the estimate is 11-15 % high: the tire's tangential
    stiffness (F_z μ r²/(σ ζ₀) = 27.5 kN·m/rad at the wheel) is in series with the 10 kN·m/rad
    shaft and lowers the effective stiffness by 27 % (√0.73 = 0.86 in frequency). With the two
    in series the estimate is within 5 %: what remains is the tire's slip damper in series
    with its spring (relaxation) and the non-proportional damping (ζ up to 0.4), which move
    |λ| by a few per cent either way (the undamped three-inertia chain crank–wheel–vehicle
    gives the series value to 0.8 %, so the wheel inertia is not it).
    """
    for gear in GEARS:
        case = analysis.case(gear, "locked")
        f, est = case.shuffle.frequency_hz, case.estimate
        assert est.k_tire == pytest.approx(27522.0, rel=1e-3)
        assert f == pytest.approx(est.series_frequency_hz, rel=0.05)
        assert 0.80 * est.frequency_hz < f < 0.95 * est.frequency_hz
        # the reflected engine-side inertia grows with the square of the total ratio
        ratio = driveline_parameters()[f"gearbox.ratio_{gear}"] * 3.64
        assert est.J_engine == pytest.approx((0.42 + 0.092 + 0.026) * ratio**2 + 0.05 * 3.64**2)


def test_open_converter_damps_what_reaches_the_vehicle(analysis):
    """Open converter: engine torque reaches the vehicle through a well-damped mode of the
    engine on the fluid coupling, the gain has no shuffle resonance, and the drive-shaft
    torsional mode that remains (turbine side only) is filtered out by the converter."""
    for gear in GEARS:
        locked, open_ = analysis.case(gear, "locked"), analysis.case(gear, "open")
        shuffle, carrier = locked.shuffle, open_.response_mode
        assert carrier is not None
        # far better damped: ζ 0.71-0.83 against 0.19-0.41 locked
        assert carrier.damping_ratio >= WELL
        assert carrier.damping_ratio >= 2.0 * shuffle.damping_ratio
        assert carrier.frequency_hz < shuffle.frequency_hz
        # its damping is the converter's slip loss (energy estimate)
        assert max(carrier.damping_sources, key=carrier.damping_sources.get) == "converter"
        # no resonance worth the name, and well below the locked one
        assert open_.resonance_db()[0] < 3.0
        assert open_.resonance_db()[0] < locked.resonance_db()[0]
        # the remaining torsional mode: turbine + gearbox against the wheels, higher than the
        # locked shuffle (the engine inertia is not in it), hardly excited, no vehicle motion
        torsion = open_.shuffle
        assert torsion is not None
        assert torsion.frequency_hz > 1.5 * shuffle.frequency_hz
        assert torsion.energy.get("converter.w_t", 0.0) > 0.3
        assert torsion.vehicle_share < 0.02
        assert torsion.tip_in_amplitude < shuffle.tip_in_amplitude / 20.0
        # but not better damped itself: the converter's fluid inertia keeps its torque from
        # following the turbine at 10-14 Hz (stated in the report; see the final reply)
        assert torsion.damping_ratio < 1.2 * shuffle.damping_ratio


def test_energy_identifies_the_shuffle_not_the_converter_fluid_mode(analysis):
    """The locked converter has a less damped oscillatory mode at about 1 Hz (fluid and free
    stator at Q = 0, no loss slope); a frequency/damping criterion alone would pick it."""
    for gear in GEARS:
        case = analysis.case(gear, "locked")
        fluid = [m for m in case.mechanical_modes() if m.damping_ratio < 0.01]
        assert len(fluid) == 1
        mode = fluid[0]
        assert 0.5 < mode.frequency_hz < 1.5
        converter = mode.energy.get("converter.Q", 0.0) + mode.energy.get("converter.w_s", 0.0)
        assert converter > 0.99
        assert mode.shaft_share < 1e-3
        assert case.shuffle is not mode
        assert mode.tip_in_amplitude < case.shuffle.tip_in_amplitude / 50.0


def test_mode_energies_add_up_and_the_shuffle_damping_is_mostly_tire_slip(analysis):
    for case in analysis.cases.values():
        for m in case.mechanical_modes():
            assert sum(m.energy.values()) == pytest.approx(1.0, abs=1e-9)
        s = case.shuffle
        if case.lockup == "locked":
            total = sum(s.damping_sources.values())
            assert total == pytest.approx(s.damping_ratio, rel=0.05)
            assert max(s.damping_sources, key=s.damping_sources.get) == "tire"
            assert 0.0 < s.damping_sources["drive_shaft"] < s.damping_sources["tire"]
    # the drive-shaft damper's share scales as d/(2√(k J_eff)): larger in fourth than first
    d1 = analysis.case("1", "locked").shuffle.damping_sources["drive_shaft"]
    d4 = analysis.case("4", "locked").shuffle.damping_sources["drive_shaft"]
    assert d4 > 2.0 * d1


@pytest.mark.parametrize("lockup", ["locked", "open"])
def test_linear_model_matches_the_nonlinear_hybrid_plant(analysis, plant, lockup):
    """A 1 N·m engine-torque step and a 1 N·m sine at the locked shuffle frequency, first
    gear, simulated with the hybrid plant from the cruise point."""
    case = analysis.case("1", lockup)
    step = step_check(
        plant, case.model, ENGINE_TORQUE, step=1.0, outputs=[ACCELERATION], t_final=2.0
    )
    assert step.error[ACCELERATION] < 0.03
    assert not step.events  # stays in the linearized modes
    f = analysis.case("1", "locked").shuffle.frequency_hz
    sweep = sine_sweep_point(
        plant, case.model, ENGINE_TORQUE, f, amplitude=1.0, outputs=[ACCELERATION]
    )
    assert abs(sweep.difference_db(ACCELERATION)) < 0.1


def test_cruise_point_errors_are_reported(plant):
    with pytest.raises(PtctrlError, match="gear must be one of"):
        cruise_modes("5", "open", "free")
    with pytest.raises(PtctrlError, match="lock-up state"):
        cruise_modes("1", "slipping", "free")
    with pytest.raises(PtctrlError, match="positive"):
        cruise_operating_point(plant, driveline_parameters(), "1", "open", -5.0)


def test_report_cli_writes_html_and_json_and_follows_the_parameters(tmp_path, capsys):
    """--set a stiffer drive shaft: the shuffle follows the two-inertia estimate."""
    out = tmp_path / "driveline"
    code = main(["report", "driveline", "--set", "drive_shaft.c=20000", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "wrote" in printed
    assert "shuffle" in printed
    page = (out / "index.html").read_text()
    assert page.count("data:image/png;base64,") == 3  # Bode, mode map, tip-in: embedded
    assert not re.search(r'src="(?!data:)', page)  # nothing external
    for text in ("Shuffle.", "Tip-in oscillation.", "Why the open converter damps it."):
        assert text in page
    data = json.loads((out / "driveline.json").read_text())
    assert data["overrides"] == {"drive_shaft.c": 20000.0}
    assert data["input"] == ENGINE_TORQUE
    assert data["output"] == ACCELERATION
    assert len(data["cases"]) == 8
    assert len(data["table"]) == 8
    for case in data["cases"]:
        assert case["operating_point"]["summary"]["residual"] <= 1e-6
        assert {"frequency_hz", "damping_ratio", "energy"} <= set(case["shuffle"])
        assert all("frequency_hz" in m and "damping_ratio" in m for m in case["modes"])
        if case["lockup"] == "locked":
            f = case["shuffle"]["frequency_hz"]
            est = case["two_inertia_estimate_hz"]["drive_shaft_and_tire"]
            assert f == pytest.approx(est, rel=0.05)
            assert 1.0 < f < 10.0
            assert case["shuffle"]["damping_ratio"] < LIGHT
    # stiffer shaft, higher shuffle: series stiffness 11.8 vs 7.3 kN·m/rad -> ×1.27
    first = next(c for c in data["cases"] if c["gear"] == "1" and c["lockup"] == "locked")
    assert first["shuffle"]["frequency_hz"] > 1.2 * 2.26


def test_study_writes_the_report_and_checks_a_tip_in_against_the_hybrid_plant(tmp_path):
    from ptctrl.study.base import StudyContext
    from ptctrl.study.driveline_modes import STUDY

    assert STUDY.name == "driveline-modes"
    lines: list[str] = []
    output = STUDY.run(StudyContext(out=tmp_path, quick=True, progress=lines.append))
    names = {p.name for p in output.files}
    assert {"index.html", "driveline.json", "bode.png", "modes.png", "tip_in.png"} <= names
    assert all(p.is_file() for p in output.files)
    s = output.summary
    # the 5 N·m tip-in in first gear: the linear model follows the hybrid plant
    assert s["gear1_locked_tip_in_linear_error"] < 0.02
    assert s["gear1_open_tip_in_linear_error"] < 0.08  # 5 N·m on a 5.7 N·m cruise torque
    assert s["gear1_locked_shuffle_zeta"] < LIGHT
    assert s["gear1_open_tip_in_mode_zeta"] >= WELL
    assert len(lines) == 2
