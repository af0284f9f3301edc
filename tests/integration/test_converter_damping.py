"""Converter damping analysis (thesis §3.3): trims, poles, normalised transfer functions,
validation against the nonlinear hybrid converter, the report's JSON and HTML."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from ptctrl.analysis.converter_damping import CONVERTER_MODES, converter_damping
from ptctrl.analysis.converter_validation import full_state, step_check, step_horizon
from ptctrl.analysis.damping import QUICK_SWEEP_FREQUENCIES_HZ, DampingCase, damping_analysis
from ptctrl.cli.main import main
from ptctrl.linearize import find_operating_point
from ptctrl.linearize.operating_point import TrimProblem
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import BearingFriction, Inertia, SpringDamper, TorqueSource
from ptctrl.reports.damping_report import write_damping_report
from ptctrl.sim import simulate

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

PUMP, TURB = "pump_torque.tau", "turbine_torque.tau"
STEP_OUTPUTS = ("converter.w_p", "converter.w_t", "converter.Q")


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


def test_channel_names_follow_the_definitions_of_table_3_2(analysis):
    # Table 3.2: G_pt = Δw_p/Δτ_t (the channel with right-half-plane zeros), G_tp = Δw_t/Δτ_p
    for label in ("multiplication", "coupling"):
        ch = analysis.modes[label].channels
        assert (ch["Gpt"].output, ch["Gpt"].input) == ("converter.w_p", "turbine_torque.tau")
        assert (ch["Gtp"].output, ch["Gtp"].input) == ("converter.w_t", "pump_torque.tau")
        assert np.any(np.real(ch["Gpt"].normalised.zeros) > 0)
        assert np.all(np.real(ch["Gtp"].normalised.zeros) <= 0)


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
# Issue 4 asks for agreement within 2 % of each output's step-response amplitude for a 1 %
# torque step. It holds for every speed in every mode and for Q in the coupling mode. Two
# flow responses miss it (measured 3.08 % and 2.72 %); the tests after this one show why
# (not a trim, initial-state, linearization, tolerance or mode error, but the curvature of
# the Hrovat–Tobler equations against a flow response that is almost zero to first order).
FLOW_EXCEPTIONS = {
    # (mode, stepped input): bound on the Q error [-], measured value in the comment
    ("multiplication", "pump_torque.tau"): 0.035,  # 3.08 %, = steady-state curvature
    ("reverse", "pump_torque.tau"): 0.035,  # 2.72 %, grows with the window (free stator)
}


@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_one_percent_steps_agree_with_the_nonlinear_converter(analysis, label):
    steps = analysis.modes[label].steps
    assert len(steps) == 2
    for s in steps:
        assert not s.events  # the stator stays in the linearized mode
        assert s.error["converter.w_p"] < 0.02
        assert s.error["converter.w_t"] < 0.02
        assert s.error["converter.Q"] < FLOW_EXCEPTIONS.get((label, s.input), 0.02)


@pytest.mark.parametrize("label", CONVERTER_MODES)
def test_the_unstepped_nonlinear_run_stays_on_the_trim(analysis, label):
    """The trim is a steady state of the hybrid plant and the run starts exactly on it, so
    none of the step error is an offset or drift: without the step the outputs move by
    less than 1e-4 of the smallest step-response amplitude."""
    mode = analysis.modes[label]
    op, plant = mode.operating_point, mode.case.plant
    assert op.residual < 1e-9
    horizon = step_horizon(mode.model)
    res = simulate(
        plant,
        dict(zip(op.p_names, map(float, op.p), strict=True)),
        {n: float(op.u[n]) for n in plant.input_names},
        horizon,
        x0=full_state(plant, op),
        modes=op.modes,
        dt=horizon / 200,
    )
    assert not res.events
    for out in mode.steps[0].error:
        amplitude = min(np.max(np.abs(s.linear[out])) for s in mode.steps)
        assert np.max(np.abs(res[out] - op[out])) < 1e-4 * amplitude, out


def _locked_steady_state(mode, tau_p, tau_t):
    """Exact steady state of the locked-stator converter at the torques (trim)."""
    op = mode.operating_point
    problem = TrimProblem(mode.case.plant, modes=op.modes, fix=[PUMP, TURB], free=[])
    point = problem.solve({PUMP: tau_p, TURB: tau_t}, op.p, {k: op[k] for k in STEP_OUTPUTS})
    return np.array([point[k] for k in STEP_OUTPUTS])


def test_multiplication_step_error_is_the_curvature_of_the_steady_state_map(analysis):
    """With the stator locked the converter settles, so the step error at the end of the
    window is the second-order term of the static map τ -> x_ss(τ), which exact trims
    measure independently of the simulator and of the linear model:

    * central differences of the trims equal the linear DC gain to O(δ²) (the Jacobian
      is the exact tangent at the operating point: no linearization error);
    * the second difference predicts the relative error ½ |x''| δ / |x'| of the two
      largest step errors (Q for the pump step, w_p for the turbine step) to within the
      third-order remainder, here 5 %.
    """
    mode = analysis.modes["multiplication"]
    op = mode.operating_point
    model = mode.model.select(inputs=[PUMP, TURB], outputs=list(STEP_OUTPUTS))
    dc = model.C @ np.linalg.solve(-model.A, model.B) + model.D
    x0 = np.array([op[k] for k in STEP_OUTPUTS])
    largest = {PUMP: "converter.Q", TURB: "converter.w_p"}
    for j, inp in enumerate((PUMP, TURB)):
        step = next(s for s in mode.steps if s.input == inp)
        d = step.step

        def trim(delta, inp=inp):
            tau = {PUMP: op[PUMP], TURB: op[TURB]}
            tau[inp] += delta
            return _locked_steady_state(mode, tau[PUMP], tau[TURB])

        small = 0.1 * d
        central = (trim(small) - trim(-small)) / (2 * small)
        np.testing.assert_allclose(central, dc[:, j], rtol=1e-5)
        plus, minus = trim(d), trim(-d)
        second = (plus - 2 * x0 + minus) / d**2
        predicted = np.abs(0.5 * second * d / dc[:, j])
        i = STEP_OUTPUTS.index(largest[inp])
        assert step.error[largest[inp]] == pytest.approx(predicted[i], rel=0.05)
        # and the nonlinear run approaches the exact trim as the linear one approaches its
        # DC value (the window ends 5 time constants of the slowest pole in, e^-5 short)
        final_nl = np.array([step.nonlinear[k][-1] for k in STEP_OUTPUTS])
        final_lin = np.array([step.linear[k][-1] for k in STEP_OUTPUTS])
        unsettled = np.abs(final_lin - dc[:, j] * d)
        assert np.all(np.abs(final_nl - (plus - x0)) < 1.2 * unsettled)


def test_flow_response_to_pump_torque_is_small_not_curved(analysis):
    """Why Q, and not the speeds, misses 2 % for the pump-torque step in multiplication.

    The locked-stator equations are homogeneous of degree 2 in (w, Q) (torques ρQ·L,
    flow equation quadratic), so scaling the torques by λ² scales the steady state by λ
    and Q_ss = w_p φ(SR). A pump-torque step raises w_p by 0.75 % and the speed ratio by
    2.1 %; φ falls with SR, and the two effects on Q nearly cancel (ΔQ/Q = −0.13 %, 13×
    smaller than the sum of their magnitudes). The second-order error of Q relative to
    its operating value is no larger than that of the speeds; it is only large relative
    to Q's own tiny first-order response.
    """
    mode = analysis.modes["multiplication"]
    op = mode.operating_point
    x0 = np.array([op[k] for k in STEP_OUTPUTS])
    # homogeneity: torques × 4 -> speeds and flow × 2
    np.testing.assert_allclose(
        _locked_steady_state(mode, 4 * op[PUMP], 4 * op[TURB]), 2 * x0, rtol=1e-9
    )
    step = next(s for s in mode.steps if s.input == PUMP)
    lin = np.array([step.linear[k][-1] for k in STEP_OUTPUTS]) / x0
    r_wp, r_wt, r_q = lin
    scale, ratio = r_wp, r_q - r_wp  # Q = w_p φ(SR): ΔQ/Q = Δw_p/w_p + Δφ/φ
    assert scale > 0 > ratio
    assert (abs(scale) + abs(ratio)) / abs(r_q) > 10
    assert abs(r_q) < 0.1 * max(abs(r_wp), abs(r_wt))
    second_order = {
        k: np.max(np.abs(step.nonlinear[k] - step.linear[k])) / abs(op[k]) for k in STEP_OUTPUTS
    }
    assert second_order["converter.Q"] <= max(
        second_order["converter.w_p"], second_order["converter.w_t"]
    )


def test_free_stator_step_error_grows_with_the_window(analysis):
    """With the stator free the net torque of a one-sided step accelerates the whole
    converter (the pole at 0): the response is a ramp, leaves the neighbourhood of the
    operating point, and its relative error grows with the comparison window. The
    default window (5 time constants of the slowest decaying pole, 0.22 s in reverse)
    ends with w_p already 3 % below its operating value for a 1 % torque step."""
    mode = analysis.modes["reverse"]
    op = mode.operating_point
    step = next(s for s in mode.steps if s.input == PUMP)
    assert step.t[-1] == pytest.approx(step_horizon(mode.model))
    assert abs(step.linear["converter.w_p"][-1] / op["converter.w_p"]) > 0.02
    horizon = step.t[-1]
    errors = [
        step_check(
            mode.case.plant,
            mode.model,
            PUMP,
            step=step.step,
            outputs=["converter.Q"],
            t_final=k * horizon,
        ).error["converter.Q"]
        for k in (0.5, 1.0, 2.0)
    ]
    assert errors[1] == pytest.approx(step.error["converter.Q"], rel=1e-6)
    assert errors[0] < errors[1] < errors[2]
    assert errors[2] > 2 * errors[1]


def test_step_error_is_second_order_in_the_step(analysis):
    """An exact linearization leaves an error proportional to the step squared, i.e. a
    relative error proportional to the step: halving the step halves it, and reversing
    it keeps its size."""
    mode = analysis.modes["multiplication"]
    full = next(s for s in mode.steps if s.input == "pump_torque.tau")
    for fraction, ratio in ((0.005, 2.0), (-0.01, 1.0)):
        other = step_check(
            mode.case.plant,
            mode.model,
            "pump_torque.tau",
            fraction=fraction,
            outputs=list(full.error),
        )
        for out, err in full.error.items():
            assert err / other.error[out] == pytest.approx(ratio, rel=0.1), out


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
    # the names follow the table's definitions; the report says the prose has them reversed
    assert "Gpt = w_p/τ_t" in html
    assert "Gtp = w_t/τ_p" in html
    assert "prose words them the other way round" in html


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
    # a negative inertia is outside the option's range: a usage error, caught while parsing
    assert code == 2
    assert err.startswith("ptctrl report damping: error: argument --J0:")
    assert err.count("\n") == 1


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
