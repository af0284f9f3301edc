"""Converter damping analysis (thesis §3.3): trims, poles, normalised transfer functions,
validation against the nonlinear hybrid converter, the report's JSON and HTML."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from ptctrl.analysis.converter_damping import (
    CONVERTER_MODES,
    QUICK_SWEEP_FREQUENCIES_HZ,
    DampingCase,
    converter_damping,
    damping_analysis,
)
from ptctrl.analysis.converter_validation import step_check
from ptctrl.cli.main import main
from ptctrl.linearize import find_operating_point
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import BearingFriction, Inertia, SpringDamper, TorqueSource
from ptctrl.reports.damping_report import write_damping_report

pytestmark = pytest.mark.integration

# Independent numpy prototype of the same equations (Table 3.1 defaults), full precision:
# trimmed points and eigenvalues at the three operating points of the notes.
REFERENCE = {
    "multiplication": {
        "point": {
            "w_p": 226.8935482888,
            "w_t": 128.3546151846,
            "w_s": 0.0,
            "Q": 0.06183921578686,
            "tau_p": 100.0,
            "tau_t": -150.0,
        },
        "tau_s": 50.0,
        "eig": [-136.308142743384, -47.175979092597, -5.455783225827],
    },
    "coupling": {
        "point": {
            "w_p": 223.0,
            "w_t": 205.0,
            "w_s": 11.419980038963962,
            "Q": 0.034619097218361816,
            "tau_p": 63.91694430293085,
            "tau_t": -63.91694430293085,
        },
        "eig": [
            -49.85843724282 + 62.29715703723j,
            -49.85843724282 - 62.29715703723j,
            -11.71476332032,
            0.0,
        ],
    },
    "reverse": {
        "point": {
            "w_p": 165.0,
            "w_t": 376.0,
            "w_s": 136.36363636363635,
            "Q": -0.07262124232819177,
            "tau_p": -241.2988923688521,
            "tau_t": 241.2988923688521,
        },
        "eig": [-249.0136125694, -87.36045342517, -22.39483115969, 0.0],
    },
}

# Table 3.1
RHO, L_F, AREA = 840.0, 0.28, 0.0097
I_P, I_T, I_S = 0.092, 0.026, 0.012
S_P, S_T, S_S = -0.001, -0.00002, 0.002
J0 = I_P + I_S + I_T


@pytest.fixture(scope="module")
def analysis():
    return converter_damping(quick=True)


@pytest.fixture(scope="module")
def report(analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("damping")
    return write_damping_report(analysis, out)


def mass_matrix(locked: bool) -> np.ndarray:
    M = np.array(
        [
            [I_P, 0, 0, RHO * S_P],
            [0, I_T, 0, RHO * S_T],
            [0, 0, I_S, RHO * S_S],
            [RHO * S_P, RHO * S_T, RHO * S_S, RHO * L_F / AREA],
        ]
    )
    keep = [0, 1, 3] if locked else [0, 1, 2, 3]
    return M[np.ix_(keep, keep)]


# -- operating points and poles ---------------------------------------------------------------
@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_trimmed_points_match_the_independent_prototype(analysis, label):
    mode = analysis.modes[label]
    values = mode.point_values()
    for key, ref in REFERENCE[label]["point"].items():
        assert values[key] == pytest.approx(ref, rel=1e-6, abs=1e-9), key
    if label == "multiplication":
        assert mode.operating_point["converter.tau_s"] == pytest.approx(50.0, rel=1e-6)
        assert mode.operating_point.modes == {"converter.stator": "locked"}
    else:
        assert mode.operating_point.modes == {"converter.stator": "free"}


@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_eigenvalues_match_the_independent_prototype(analysis, label):
    poles = analysis.modes[label].poles()
    ref = np.array(REFERENCE[label]["eig"], dtype=complex)
    for r in ref:
        d = np.min(np.abs(poles - r))
        assert d <= 1e-6 * max(abs(r), 1.0), (r, poles)


def test_multiplication_poles_are_stable_and_real(analysis):
    poles = analysis.modes["multiplication"].poles()
    assert np.all(poles.real < -1.0)
    assert np.all(np.abs(poles.imag) < 1e-9 * np.abs(poles))
    for mode in analysis.modes["multiplication"].modes():
        assert mode.damping_ratio == pytest.approx(1.0)


@pytest.mark.parametrize("label", ["coupling", "reverse"])
def test_free_stator_integrator_is_removed_by_the_normalisation(analysis, label):
    mode = analysis.modes[label]
    model = mode.model
    # the momentum integrator: a pole at 0 in every raw transfer function
    for ch in mode.channels.values():
        assert np.min(np.abs(ch.raw.poles)) < 1e-9
        assert np.min(np.abs(ch.normalised.poles)) > 1.0
        assert ch.normalised.cancelled.size == 1
    # independent low-frequency limit: with the right null vector v of A and the total
    # momentum l = [1 1 1 0] M, G(s) -> v_out (lᵀB) / (lᵀv s) with lᵀB = 1 for either
    # torque, so J0 s G(s) -> J0 v_out / (lᵀ v) for every input
    _, _, vh = np.linalg.svd(model.A)
    v = vh[-1]
    momentum = np.array([1.0, 1.0, 1.0, 0.0]) @ mass_matrix(locked=False)
    np.testing.assert_allclose(momentum @ model.B, [1.0, 1.0], rtol=1e-9)
    index = {"converter.w_p": 0, "converter.w_t": 1}
    for ch in mode.channels.values():
        expected = J0 * v[index[ch.output]] / (momentum @ v)
        g0 = ch.low_frequency_gain()
        assert np.isfinite(g0)
        assert g0.real == pytest.approx(expected, rel=1e-7)
        assert abs(g0.imag) < 1e-9
        # and J0 s G(s) evaluated on the un-normalised state-space model agrees
        s = 1e-5j
        sub = model.select(inputs=[ch.input], outputs=[ch.output])
        G = (sub.C @ np.linalg.solve(s * np.eye(4) - sub.A, sub.B))[0, 0]
        assert J0 * s * G == pytest.approx(expected, rel=1e-4)


@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_high_frequency_gains_are_the_inverse_mass_matrix(analysis, label):
    """G(s) -> (M⁻¹)_out,in / s: the shaft hit by the torque first feels its own inertia
    (and the fluid's), so k of G/G0 is J0 (M⁻¹)_out,in."""
    mode = analysis.modes[label]
    Minv = np.linalg.inv(mass_matrix(locked=label == "multiplication"))
    row = {"converter.w_p": 0, "converter.w_t": 1}
    col = {"pump_torque.tau": 0, "turbine_torque.tau": 1}
    for ch in mode.channels.values():
        assert ch.raw.poles.size - ch.raw.zeros.size == 1
        expected = Minv[row[ch.output], col[ch.input]]
        assert ch.raw.gain == pytest.approx(expected, rel=1e-9)
        assert ch.normalised.gain == pytest.approx(J0 * expected, rel=1e-9)
    # the thesis's reading: direct channels exceed 0 dB at high frequency (J0/I_p, J0/I_t),
    # cross channels are low-pass
    resp = {n: ch.response.magnitude_db for n, ch in mode.channels.items()}
    assert resp["Gpp"][-1] > 0
    assert resp["Gtt"][-1] > 0
    assert resp["Gpt"][-1] < -20
    assert resp["Gtp"][-1] < -20


def test_channel_names_follow_the_thesis_wording(analysis):
    ch = analysis.modes["coupling"].channels
    assert (ch["Gpt"].output, ch["Gpt"].input) == ("converter.w_t", "pump_torque.tau")
    assert (ch["Gtp"].output, ch["Gtp"].input) == ("converter.w_p", "turbine_torque.tau")


def test_J0_choice_shifts_every_gain_by_the_inertia_ratio():
    a = converter_damping(J0="I_p+I_t", validate=False)
    b = converter_damping(validate=False)
    assert a.normalisation_inertia == pytest.approx(I_P + I_T)
    assert b.normalisation_inertia == pytest.approx(J0)
    shift = 20 * np.log10((I_P + I_T) / J0)
    for label in CONVERTER_MODES:
        for name in ("Gpp", "Gpt", "Gtp", "Gtt"):
            da = a.modes[label].channels[name].response.magnitude_db
            db = b.modes[label].channels[name].response.magnitude_db
            np.testing.assert_allclose(da - db, shift, atol=1e-9)


# -- validation against the nonlinear converter -------------------------------------------------
@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_one_percent_steps_agree_with_the_nonlinear_converter(analysis, label):
    steps = analysis.modes[label].steps
    assert len(steps) == 2
    for s in steps:
        assert not s.events  # the stator stays in the linearized mode
        assert s.error["converter.w_p"] < 0.02
        assert s.error["converter.w_t"] < 0.02
        # the flow is the most nonlinear signal: up to 3.1 % for a 1 % step (second order,
        # see the halving test below)
        assert s.error["converter.Q"] < 0.035


def test_step_error_is_second_order_in_the_step(analysis):
    """An exact linearization leaves an error proportional to the step squared, i.e. a
    relative error proportional to the step: halving the step halves it."""
    mode = analysis.modes["multiplication"]
    full = next(s for s in mode.steps if s.input == "pump_torque.tau")
    half = step_check(
        mode.case.plant,
        mode.model,
        "pump_torque.tau",
        fraction=0.005,
        outputs=list(full.error),
    )
    for out, err in full.error.items():
        assert err / half.error[out] == pytest.approx(2.0, rel=0.1), out


@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_sine_sweep_gains_agree_with_the_linear_gains(analysis, label):
    mode = analysis.modes[label]
    assert [p.frequency_hz for p in mode.sweep] == list(QUICK_SWEEP_FREQUENCIES_HZ)
    expected_input = "turbine_torque.tau" if label == "reverse" else "pump_torque.tau"
    assert mode.sweep[0].input == expected_input
    rows = mode.sweep_rows()
    checked = [r for r in rows if r["linear_gain_db"] > -40.0]
    assert len(checked) == len(QUICK_SWEEP_FREQUENCIES_HZ)
    for r in checked:
        assert abs(r["nonlinear_gain_db"] - r["linear_gain_db"]) <= 1.0, r
    # both measured outputs (direct and cross channel) agree too
    for p in mode.sweep:
        for out in p.nonlinear_gain:
            assert abs(p.difference_db(out)) <= 1.0


def test_coupling_sweep_at_low_frequency_locks_the_stator(analysis):
    """At 0.5 Hz the ±10 N·m pump torque swings the free stator's speed by more than its
    operating value (linear prediction), so the one-way clutch locks during the run."""
    mode = analysis.modes["coupling"]
    model = mode.model
    w = 2 * np.pi * 0.5
    i_s = model.state_names.index("converter.w_s")
    X = np.linalg.solve(1j * w * np.eye(4) - model.A, model.B[:, 0])
    assert 10 * abs(X[i_s]) > mode.operating_point["converter.w_s"]
    assert any(e.path == "converter.stator" for e in mode.sweep[0].events)
    assert all(not p.events for p in mode.sweep[1:])


# -- report --------------------------------------------------------------------------------
def _is_pair(v) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(isinstance(x, float) for x in v)


def check_schema(data: dict, modes=CONVERTER_MODES) -> None:
    assert set(data) == {"normalisation_inertia", "modes"}
    assert isinstance(data["normalisation_inertia"], float)
    assert list(data["modes"]) == list(modes)
    for m in data["modes"].values():
        assert set(m) == {"operating_point", "poles", "transfer_functions", "sweep"}
        assert set(m["operating_point"]) == {"w_p", "w_t", "w_s", "Q", "tau_p", "tau_t"}
        assert all(isinstance(v, float) for v in m["operating_point"].values())
        assert m["poles"]
        assert all(_is_pair(p) for p in m["poles"])
        assert set(m["transfer_functions"]) == {"Gpp", "Gtp", "Gpt", "Gtt"}
        for tf in m["transfer_functions"].values():
            assert set(tf) == {"zeros", "poles", "gain"}
            assert isinstance(tf["gain"], float)
            assert all(_is_pair(z) for z in tf["zeros"])
            assert tf["poles"]
            assert all(_is_pair(p) for p in tf["poles"])
            assert len(tf["zeros"]) <= len(tf["poles"])
        assert isinstance(m["sweep"], list)
        assert m["sweep"]
        for row in m["sweep"]:
            assert set(row) == {"frequency_hz", "linear_gain_db", "nonlinear_gain_db"}
            assert all(isinstance(v, float) for v in row.values())


def test_damping_json_follows_the_schema(analysis, report):
    data = json.loads((report.parent / "damping.json").read_text())
    check_schema(data)
    assert data["normalisation_inertia"] == pytest.approx(J0)
    assert data == json.loads(json.dumps(analysis.to_json_dict()))
    m = data["modes"]["coupling"]
    assert m["operating_point"]["w_s"] == pytest.approx(11.41998, rel=1e-5)
    # normalised TFs of the free modes have no pole at the origin; the mode poles do
    assert min(np.hypot(*p) for p in m["poles"]) < 1e-9
    for tf in m["transfer_functions"].values():
        assert min(np.hypot(*p) for p in tf["poles"]) > 1.0


def test_html_is_self_contained(report):
    html = report.read_text(encoding="utf-8")
    srcs = re.findall(r"<img[^>]*\ssrc=\"([^\"]*)\"", html)
    assert len(srcs) == 9  # gain, step and sweep figure of each mode
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<script" not in html
    assert "stylesheet" not in html
    for text in ("Table 3.2", "207", "Gpt", "Gtp", "converter-less", "I_p + I_s + I_t"):
        assert text in html


def test_html_renders_in_headless_chromium(report, tmp_path):
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("chromium is not installed: headless rendering not checked")
    shot = tmp_path / "shot.png"
    proc = subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--screenshot={shot}",
            "--window-size=1200,3000",
            report.as_uri(),
        ],
        capture_output=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")[-2000:]
    assert shot.stat().st_size > 10_000


def test_cli_report_damping(tmp_path, capsys):
    code = main(["report", "damping", "--quick", "--J0", "I_p+I_t", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "I_p + I_t" in out
    data = json.loads((tmp_path / "damping.json").read_text())
    check_schema(data)
    assert data["normalisation_inertia"] == pytest.approx(I_P + I_T)
    assert (tmp_path / "index.html").is_file()


def test_cli_report_damping_rejects_a_bad_J0(tmp_path, capsys):
    code = main(["report", "damping", "--quick", "--J0", "-1", "--out", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 1
    assert err.startswith("ptctrl: error:")
    assert "J0" in err


# -- a user's own plant ---------------------------------------------------------------------
def test_report_works_for_a_user_plant(tmp_path):
    """Two inertias on a damped shaft with Coulomb bearing drag: the generic API with a
    ``(plant, operating_point, inputs, outputs)`` tuple."""
    b = PlantBuilder()
    t1, t2 = b.add(TorqueSource("T1")), b.add(TorqueSource("T2"))
    j1, shaft, j2 = b.add(Inertia("J1")), b.add(SpringDamper("shaft")), b.add(Inertia("J2"))
    brg = b.add(BearingFriction("brg"))
    b.connect(t1.flange, j1.flange_a)
    b.connect(j1.flange_b, shaft.flange_a)
    b.connect(shaft.flange_b, j2.flange_a)
    b.connect(j2.flange_b, brg.flange)
    b.connect(t2.flange, brg.flange)
    plant = b.build()
    params = {
        "J1.J": 0.2,
        "J2.J": 0.6,
        "shaft.c": 800.0,
        "shaft.d": 1.0,
        "brg.d": 0.4,
        "brg.tau_coulomb": 2.0,
    }
    op = find_operating_point(
        plant, params, fix={"T1.tau": 20.0, "T2.tau": 0.0}, guess={"J1.w": 40.0, "J2.w": 40.0}
    )
    case = (plant, op, ["T1.tau", "T2.tau"], ["J1.w", "J2.w"])
    result = damping_analysis(
        {"cruise": case}, J0=0.8, sweep_frequencies=(1.0, 8.0), title="Shaft damping"
    )
    mode = result.modes["cruise"]
    assert isinstance(mode.case, DampingCase)
    assert set(mode.channels) == {
        f"{o} / {i}" for i in ("T1.tau", "T2.tau") for o in ("J1.w", "J2.w")
    }
    assert mode.model.is_stable()
    assert all(s.max_error < 0.02 for s in mode.steps[:1])
    assert all(abs(r["difference_db"]) < 1.0 for r in mode.sweep_rows())
    path = write_damping_report(result, tmp_path)
    data = json.loads((tmp_path / "damping.json").read_text())
    assert set(data["modes"]["cruise"]) == {
        "operating_point",
        "poles",
        "transfer_functions",
        "sweep",
    }
    assert set(data["modes"]["cruise"]["operating_point"]) == {
        "J1.w",
        "J2.w",
        "shaft.phi_rel",
        "T1.tau",
        "T2.tau",
    }
    html = path.read_text(encoding="utf-8")
    assert "Shaft damping" in html
    assert "Table 3.2" not in html
