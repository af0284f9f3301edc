"""Converter characteristic and sensitivity from the assembled plant (thesis §3.1–3.2).

Reference numbers come from an independent numpy/scipy implementation of the same
Hrovat–Tobler model (scalar ``brentq`` root finding on the flow equation with the
one-way-clutch complementarity; Table 3.1 data, Deur friction, physical reverse angles,
w_p = 200 rad/s), or from physics: closed forms, energy balance, homogeneity.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from ptctrl.analysis import (
    UNSOLVABLE_BAND,
    converter_characteristic,
    converter_sensitivity,
)
from ptctrl.cli.main import main
from ptctrl.errors import OperatingPointError, ParameterError
from ptctrl.plant.converter.hydrodynamics import Geometry, forward_branch, reverse_branch
from ptctrl.plant.parameters import load_parameters, packaged_parameter_file
from ptctrl.powertrain.converter_steady_state import ConverterTrimBatch, trim_batch
from ptctrl.study.base import StudyContext

W_P = 200.0

#: Independent prototype (numpy/scipy, brentq to 1e-16): speed ratio -> values.
PROTOTYPE = {
    0.0: dict(mode="locked", TR=2.0209202995127593, K=21.70392449931573, Q=0.06476191776836562),
    0.5: dict(mode="locked", TR=1.5794300699634962, K=22.416905735019082, Q=0.0569107781979228),
    0.8: dict(mode="locked", TR=1.1779938397992886, K=24.708238295041117, Q=0.04181646253691827),
    0.95: dict(mode="free", TR=1.0, K=30.51381560859854, Q=0.026946109582350414),
    1.05: dict(mode="free", TR=1.0, K=55.60492207541433, Q=-0.008457544402614096),
    1.5: dict(mode="free", TR=1.0, K=18.46454672508099, Q=-0.04799659345147461),
    2.5: dict(mode="free", TR=1.0, K=9.540487998155808, Q=-0.09815497508887214),
}
PROTOTYPE_COUPLING_POINT = 0.9091174407239369
PROTOTYPE_TAU_P = {0.5: 79.59919216068303, 1.5: -117.32287303278454}
PROTOTYPE_STATOR_SPEED = {0.95: 45.71673236233599, 1.5: 165.2892561983471}

LOSSLESS = {"converter.C_sh_p": 0.0, "converter.C_sh_t": 0.0, "converter.C_sh_s": 0.0}
LOSSLESS["converter.C_f"] = 0.0


@pytest.fixture(scope="module")
def nominal():
    return converter_characteristic()


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# -- key figures ----------------------------------------------------------------------------
def test_key_figures_in_the_thesis_ranges(nominal):
    assert 1.8 <= nominal.stall_torque_ratio <= 2.3
    assert 19.0 <= nominal.stall_capacity_factor <= 25.0
    assert 0.85 <= nominal.coupling_point <= 0.93
    assert 0.85 <= nominal.peak_efficiency <= 0.97


def test_default_grid_and_modes(nominal):
    sr = nominal.speed_ratio
    drive = sr < 1.0
    assert drive.sum() >= 50
    assert sr[drive].min() == 0.0
    assert sr[drive].max() == pytest.approx(0.95)
    assert sr[~drive].min() == pytest.approx(1.05)
    assert sr[~drive].max() == pytest.approx(2.5)
    # locked below the coupling point, free above it; the clutch rule holds everywhere
    assert np.all(nominal.stator_mode[drive & (sr < nominal.coupling_point)] == "locked")
    assert np.all(nominal.stator_mode[sr > nominal.coupling_point] == "free")
    locked = nominal.stator_mode == "locked"
    assert np.all(nominal.stator_torque[locked] >= 0.0)
    assert np.all(nominal.stator_speed[locked] == 0.0)
    assert np.all(nominal.stator_speed[~locked] >= 0.0)
    assert np.allclose(nominal.stator_torque[~locked], 0.0, atol=1e-9)


@pytest.mark.parametrize("sr", sorted(PROTOTYPE))
def test_agrees_with_independent_prototype(sr):
    ref = PROTOTYPE[sr]
    ch = converter_characteristic(speed_ratios=[sr])
    assert ch.stator_mode[0] == ref["mode"]
    assert rel(ch.torque_ratio[0], ref["TR"]) < 1e-6
    assert rel(ch.capacity_factor[0], ref["K"]) < 1e-6
    assert rel(ch.flow[0], ref["Q"]) < 1e-6
    if sr in PROTOTYPE_TAU_P:
        assert rel(ch.pump_torque[0], PROTOTYPE_TAU_P[sr]) < 1e-6
    if sr in PROTOTYPE_STATOR_SPEED:
        assert rel(ch.stator_speed[0], PROTOTYPE_STATOR_SPEED[sr]) < 1e-6


def test_coupling_point_and_peak_efficiency_agree_with_prototype(nominal):
    assert rel(nominal.coupling_point, PROTOTYPE_COUPLING_POINT) < 1e-6
    assert abs(nominal.coupling_point - PROTOTYPE_COUPLING_POINT) < 1e-9
    # stall figures come from the hidden stall column, independent of the grid
    assert rel(nominal.stall_torque_ratio, PROTOTYPE[0.0]["TR"]) < 1e-6
    assert rel(nominal.stall_capacity_factor, PROTOTYPE[0.0]["K"]) < 1e-6
    # free stator: TR = 1, so the efficiency is SR; the grid's largest drive SR is 0.95
    assert nominal.peak_efficiency == pytest.approx(0.95, rel=1e-9)
    assert nominal.peak_efficiency_speed_ratio == pytest.approx(0.95)


def test_coupling_point_does_not_depend_on_the_grid(nominal):
    coarse = converter_characteristic(speed_ratios=[0.2, 0.4, 0.6])
    assert abs(coarse.coupling_point - nominal.coupling_point) < 1e-9


def test_locked_flow_matches_the_closed_form(nominal):
    """With zero inlet angles, unit shock coefficients and F = V², the locked flow
    equation reduces to V² (Σ tan² α + C_f) = w_p²(r_p² − r_s²) + w_t²(r_t² − r_p²)."""
    par = nominal.parameters
    s2 = sum(math.tan(par[f"converter.alpha_{k}"]) ** 2 for k in "pts") + par["converter.C_f"]
    r_p, r_t, r_s = (par[f"converter.r_{k}"] for k in "pts")
    locked = nominal.stator_mode == "locked"
    w_p, w_t = nominal.pump_speed[locked], nominal.turbine_speed[locked]
    V = np.sqrt((w_p**2 * (r_p**2 - r_s**2) + w_t**2 * (r_t**2 - r_p**2)) / s2)
    assert np.allclose(nominal.flow[locked], V * par["converter.A"], rtol=1e-10, atol=0)


# -- physics --------------------------------------------------------------------------------
def test_lossless_converter_absorbs_no_torque_at_stall():
    ch = converter_characteristic(LOSSLESS, speed_ratios=[0.0, 0.3, 0.5, 0.8])
    scale = abs(ch.turbine_torque[0])  # the turbine still carries torque
    assert scale > 1.0
    assert abs(ch.pump_torque[0]) < 1e-9 * scale
    # and without losses every drive point transmits all the power
    assert np.allclose(ch.efficiency[1:], 1.0, rtol=1e-9)
    assert np.allclose(ch.loss_power, 0.0, atol=1e-9 * scale * W_P)


def _fluid_loss(ch, i: int) -> float:
    """|Q|·P_L from the component's fluid formulas at the solution."""
    par = {k.split(".", 1)[1]: v for k, v in ch.parameters.items()}
    names = ["rho", "A", "r_p", "r_t", "r_s", "alpha_p", "alpha_t", "alpha_s"]
    names += ["alpha_p_in", "alpha_t_in", "alpha_s_in", "C_sh_p", "C_sh_t", "C_sh_s", "C_f"]
    g = Geometry(*(par[n] for n in names))
    branch = forward_branch if ch.flow[i] >= 0 else reverse_branch
    fb = branch(g, ch.pump_speed[i], ch.turbine_speed[i], ch.stator_speed[i], ch.flow[i])
    return abs(ch.flow[i]) * float(fb.P_L)


def test_power_balance_at_every_point(nominal):
    shaft = (
        nominal.pump_speed * nominal.pump_torque + nominal.turbine_speed * nominal.turbine_torque
    )
    assert np.all(nominal.loss_power > 0.0)
    assert np.allclose(shaft, nominal.loss_power, rtol=1e-8, atol=0)
    fluid = np.array([_fluid_loss(nominal, i) for i in range(len(nominal))])
    assert np.allclose(shaft, fluid, rtol=1e-8, atol=0)


def test_homogeneity_in_pump_speed(nominal):
    for w_p in (50.0, 800.0):
        ch = converter_characteristic(w_p=w_p)
        assert np.allclose(ch.torque_ratio, nominal.torque_ratio, rtol=1e-9, atol=0)
        assert np.allclose(ch.capacity_factor, nominal.capacity_factor, rtol=1e-9, atol=0)
        assert np.allclose(ch.flow / w_p, nominal.flow / W_P, rtol=1e-9, atol=0)
        assert np.allclose(ch.pump_torque / w_p**2, nominal.pump_torque / W_P**2, rtol=1e-9)
        assert abs(ch.coupling_point - nominal.coupling_point) < 1e-9
        assert list(ch.stator_mode) == list(nominal.stator_mode)


def test_reverse_flow_points(nominal):
    rev = nominal.reverse
    assert rev.sum() >= 10
    assert np.all(nominal.speed_ratio[rev] > 1.0)
    assert np.all(nominal.flow[rev] < 0.0)
    assert np.all(nominal.stator_mode[rev] == "free")
    # free stator: the shaft torques balance, the turbine drives the pump
    assert np.allclose(nominal.torque_ratio[rev], 1.0, rtol=1e-9)
    assert np.all(nominal.turbine_torque[rev] > 0.0)
    assert np.all(nominal.efficiency[rev] < 1.0)
    assert np.all(nominal.flow[~rev] > 0.0)


def test_flow_area_scales_capacity_factor_only(nominal):
    """τ = ρ A V (…) with V = Q/A: TR and the coupling point do not depend on A, and
    K ∝ 1/√A."""
    ch = converter_characteristic({"converter.A": 0.0105})
    ratio = math.sqrt(nominal.parameters["converter.A"] / 0.0105)
    assert np.allclose(ch.torque_ratio, nominal.torque_ratio, rtol=1e-9)
    assert np.allclose(ch.capacity_factor, nominal.capacity_factor * ratio, rtol=1e-9)
    assert abs(ch.coupling_point - nominal.coupling_point) < 1e-9


def test_packaged_table_3_1_file_gives_the_defaults(nominal):
    params = load_parameters(packaged_parameter_file("honda_crv_converter"))
    ch = converter_characteristic(params, speed_ratios=[0.0, 0.5])
    assert rel(ch.torque_ratio[1], PROTOTYPE[0.5]["TR"]) < 1e-6
    assert abs(ch.coupling_point - nominal.coupling_point) < 1e-9


# -- result object --------------------------------------------------------------------------
def test_dataframe_json_and_plot(nominal):
    df = nominal.to_dataframe()
    assert len(df) == len(nominal)
    for column in ("speed_ratio", "torque_ratio", "capacity_factor", "efficiency", "flow"):
        assert np.array_equal(df[column].to_numpy(), getattr(nominal, column))
    for column in ("pump_torque", "turbine_torque", "stator_torque", "stator_speed"):
        assert column in df
    assert set(df["stator_mode"]) == {"locked", "free"}
    data = nominal.to_json_dict()
    assert list(data) == [
        "speed_ratio",
        "torque_ratio",
        "capacity_factor",
        "efficiency",
        "stator_mode",
        "coupling_point",
        "stall_torque_ratio",
        "stall_capacity_factor",
    ]
    json.dumps(data, allow_nan=False)
    fig = nominal.plot()
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 4


# -- errors ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("path", "value"),
    [("converter.A", -0.01), ("converter.r_s", -0.06), ("converter.I_p", -0.1)],
)
def test_invalid_parameters_name_the_parameter(path, value):
    with pytest.raises(ParameterError, match=path.replace(".", r"\.")):
        converter_characteristic({path: value}, speed_ratios=[0.5])
    with pytest.raises(ParameterError, match=path.replace(".", r"\.")):
        converter_sensitivity({path: value}, speed_ratios=[0.5])


@pytest.mark.parametrize(("sr", "text"), [(1.0, "1"), (-0.1, "-0.1"), (0.99, "0.99")])
def test_unsolvable_speed_ratios_are_named(sr, text):
    with pytest.raises(OperatingPointError, match=rf"speed ratio\(s\) {text}\b"):
        converter_characteristic(speed_ratios=[0.5, sr])


def test_band_edges_are_documented():
    lo, hi = UNSOLVABLE_BAND
    assert 0.95 < lo < 1.0 < hi < 1.05


def test_absurd_parameters_do_not_converge():
    # pump radius below the stator's: the pump cannot drive any flow
    with pytest.raises(OperatingPointError, match=r"no steady state at speed ratio\(s\) 0,"):
        converter_characteristic({"converter.r_p": 0.01}, speed_ratios=[0.0, 0.5])


def test_iteration_limit_and_neighbour_retries():
    batch = ConverterTrimBatch(max_iter=1)
    sr = np.linspace(0.0, 0.9, 10)
    w_p = np.full(sr.size, W_P)
    P = np.repeat(batch.parameter_vector()[:, None], sr.size, axis=1)
    exact, _ = batch.closed_form_guess("locked", sr, w_p, P)
    poor = exact * np.array([[3.0], [0.2], [0.2]])  # Q, tau_p, tau_t far off
    batch.closed_form_guess = lambda *a, **k: (poor, np.ones(sr.size, dtype=int))
    sol = batch.solve_mode("locked", sr, w_p, P, retries=0)
    assert not np.any(sol.converged)  # one Newton step is not enough
    with pytest.raises(OperatingPointError, match="max_iter"):
        ConverterTrimBatch(max_iter=0)

    # no guess at odd columns: the retry pass seeds them from converged neighbours
    batch = ConverterTrimBatch()
    holes = exact.copy()
    holes[:, 1::2] = np.nan
    batch.closed_form_guess = lambda *a, **k: (holes, np.ones(sr.size, dtype=int))
    sol = batch.solve_mode("locked", sr, w_p, P, retries=1)
    assert np.all(sol.converged)
    assert batch.batched_calls == 2
    assert np.allclose(sol.values["Q"], exact[0], rtol=1e-10)


# -- sensitivity ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sensitivity():
    return converter_sensitivity()


def test_full_sensitivity_in_one_batched_call_per_mode(monkeypatch):
    batch = trim_batch()
    sizes = []
    original = batch._run

    def spy(mode, guess, held, p):
        sizes.append((mode, held.shape[1], np.unique(p, axis=1).shape[1]))
        return original(mode, guess, held, p)

    monkeypatch.setattr(batch, "_run", spy)
    res = converter_sensitivity()
    n_cases = len(res.parameters) * len(res.levels)
    assert n_cases == 36
    assert res.speed_ratio.size >= 50
    valid = 1 + sum(1 for n in res.notes.ravel() if not n.startswith("invalid"))
    n_columns = valid * (res.speed_ratio.size + 2)  # + hidden stall and top columns
    for mode in ("locked", "free"):
        calls = [(n, n_p) for m, n, n_p in sizes if m == mode]
        # the first call of each mode holds every case, one parameter vector per column;
        # later calls are the retries and the coupling refinement, on few columns
        n_first, n_p_first = calls[0]
        assert n_p_first >= valid - 1  # r_p -50 % has no closed-form root: no guess
        assert n_columns - 2 * res.speed_ratio.size <= n_first <= n_columns
        assert all(n < n_first / 10 for n, _ in calls[1:])
    assert res.batched_calls == len(sizes)


def test_sensitivity_shapes_and_missing_cases(sensitivity):
    s = sensitivity
    shape = (len(s.parameters), len(s.levels), s.speed_ratio.size)
    assert s.efficiency.shape == s.capacity_factor.shape == shape
    i_as, j_50 = s.parameters.index("alpha_s"), s.levels.index(0.5)
    # α_s + 50 % = 97.5° is beyond the blade-angle bound: NaN and a note, no crash
    assert "invalid parameter" in s.notes[i_as, j_50]
    assert "converter.alpha_s" in s.notes[i_as, j_50]
    assert np.all(np.isnan(s.efficiency[i_as, j_50]))
    # r_p − 50 % is below r_s and r_t: no forward flow at all
    i_rp, j_m50 = s.parameters.index("r_p"), s.levels.index(-0.5)
    assert np.isnan(s.coupling_point[i_rp, j_m50])
    assert "no coupling point" in s.notes[i_rp, j_m50]
    table = s.coupling_table()
    assert len(table) == 36
    assert set(table.columns) >= {"parameter", "level", "coupling_point", "coupling_shift", "note"}
    row = table[(table.parameter == "r_p") & (table.level == -0.5)].iloc[0]
    assert math.isnan(row.coupling_point)
    assert row.note
    assert len(s.to_dataframe()) == 36 * s.speed_ratio.size
    # the nominal case is the characteristic on the same grid
    assert abs(s.nominal.coupling_point - PROTOTYPE_COUPLING_POINT) < 1e-9


def test_sensitivity_flow_area_and_nominal_consistency(sensitivity):
    s = sensitivity
    i = s.parameters.index("A")
    # τ ∝ A at fixed V: efficiency unchanged, K ∝ 1/√(1 + level)
    assert np.allclose(s.efficiency[i], s.nominal.efficiency[None, :], rtol=1e-9)
    expected = s.nominal.capacity_factor[None, :] / np.sqrt(1.0 + np.array(s.levels))[:, None]
    assert np.allclose(s.capacity_factor[i], expected, rtol=1e-9)


def test_sensitivity_coupling_point_shifts_as_the_thesis_says(sensitivity):
    """Thesis §3.2: the coupling point rises with the pump radius (Fig. 3.15) and falls
    with the stator radius (Fig. 3.19); the model agrees for ±10 %, ±20 %."""
    s = sensitivity
    order = [s.levels.index(x) for x in (-0.2, -0.1, 0.1, 0.2)]
    for name, sign in (("r_p", 1.0), ("r_s", -1.0)):
        i = s.parameters.index(name)
        points = [s.coupling_point[i, j] for j in order[:2]]
        points += [s.nominal.coupling_point] + [s.coupling_point[i, j] for j in order[2:]]
        assert np.all(sign * np.diff(points) > 0.0), (name, points)


def test_sensitivity_cases_match_single_characteristics(sensitivity):
    s = sensitivity
    i, j = s.parameters.index("r_s"), s.levels.index(0.1)
    ch = converter_characteristic({"converter.r_s": s.values[i, j]}, s.speed_ratio)
    assert np.allclose(s.efficiency[i, j], ch.efficiency, rtol=1e-10)
    assert abs(s.coupling_point[i, j] - ch.coupling_point) < 1e-9
    assert s.stall_torque_ratio[i, j] == pytest.approx(ch.stall_torque_ratio, rel=1e-10)


def test_sensitivity_plot(sensitivity):
    fig = sensitivity.plot("r_p")
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2
    assert len(fig.axes[0].lines) == len(sensitivity.levels) + 1
    assert len(sensitivity.plot("converter.alpha_t", "capacity_factor").axes) == 1
    with pytest.raises(ParameterError, match="I_p"):
        sensitivity.plot("I_p")


# -- CLI and study --------------------------------------------------------------------------
def test_cli_characteristic_json(capsys, nominal):
    code = main(["tc", "characteristic", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    assert set(data) == {
        "speed_ratio",
        "torque_ratio",
        "capacity_factor",
        "efficiency",
        "stator_mode",
        "coupling_point",
        "stall_torque_ratio",
        "stall_capacity_factor",
    }
    n = len(data["speed_ratio"])
    for key in ("torque_ratio", "capacity_factor", "efficiency", "stator_mode"):
        assert len(data[key]) == n
    assert set(data["stator_mode"]) == {"locked", "free"}
    assert data["coupling_point"] == pytest.approx(nominal.coupling_point, abs=1e-12)
    assert data["stall_capacity_factor"] == pytest.approx(PROTOTYPE[0.0]["K"], rel=1e-6)


def test_cli_characteristic_table_out_and_errors(capsys, tmp_path):
    code = main(["tc", "characteristic", "--set", "converter.A=0.0105", "--out", str(tmp_path)])
    out, _ = capsys.readouterr()
    assert code == 0
    assert "coupling point" in out
    assert "locked" in out
    for name in ("characteristic.png", "characteristic.json", "characteristic.csv"):
        assert (tmp_path / name).stat().st_size > 0
    code = main(["tc", "characteristic", "--set", "converter.A=-1"])
    _, err = capsys.readouterr()
    assert code == 1
    assert "converter.A" in err
    assert "Traceback" not in err
    assert main(["tc", "characteristic", "--help"]) == 0
    assert "examples:" in capsys.readouterr().out


def test_study_writes_its_outputs(tmp_path: Path):
    from ptctrl.study.tc_sensitivity import STUDY

    messages: list[str] = []
    context = StudyContext(
        out=tmp_path, quick=True, params={"converter.A": 0.0105}, progress=messages.append
    )
    output = STUDY.run(context)
    assert STUDY.name == "tc-sensitivity"
    pngs = sorted(p.name for p in tmp_path.glob("fig3_*.png"))
    assert len(pngs) == 12
    assert pngs[0] == "fig3_13_efficiency_A.png"
    for name in ("characteristic.png", "characteristic.csv", "characteristic.json"):
        assert (tmp_path / name).exists()
    assert (tmp_path / "coupling_shift.csv").read_text().startswith("parameter,level")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary == json.loads(json.dumps(output.summary, default=float))
    # the override reached the computation: K ∝ 1/√A
    expected_k = PROTOTYPE[0.0]["K"] * math.sqrt(0.0097 / 0.0105)
    assert summary["characteristic"]["stall_capacity_factor"] == pytest.approx(expected_k, 1e-6)
    assert all(item["holds"] for item in summary["thesis_statements"].values())
    assert any(m.startswith("sensitivity:") for m in messages)
    assert all(path.exists() for path in output.files)
