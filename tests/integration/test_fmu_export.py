"""FMU export: FMPy simulates the exported converter FMU (model exchange, CVode) and matches
ptctrl's own simulation; the FMU's functions agree with the plant's CasADi functions."""

from __future__ import annotations

import json
import shutil
import sys
import zipfile

import casadi as ca
import numpy as np
import pytest

from ptctrl.cli.main import main
from ptctrl.errors import ModeError
from ptctrl.export import FmuExportError, export_fmu
from ptctrl.plant.converter.benches import converter_between_torque_sources
from ptctrl.sim import SolverOptions, simulate

fmpy = pytest.importorskip("fmpy")
pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(
        not (shutil.which("gcc") or shutil.which("cc")), reason="needs a C compiler"
    ),
    pytest.mark.skipif(
        sys.platform not in ("linux", "darwin"), reason="FMU export builds on Linux/macOS"
    ),
]

SIGNALS = ("converter.w_p", "converter.w_t", "converter.Q")
TORQUES = {"pump_torque.tau": 100.0, "turbine_torque.tau": -150.0}
X0 = {"converter.w_p": 150.0, "converter.Q": 0.04}
T_FINAL = 3.0
DT = 0.01
RTOL = 1e-10


def _normalised_error(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b|: relative to the signal's magnitude over the run."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize(
    ("variant", "modes", "params"),
    [
        ("smooth", None, {}),
        ("hybrid", {"converter.stator": "locked"}, {"converter.A": 0.0105}),
    ],
    ids=["smooth", "hybrid-locked-stator"],
)
def test_fmpy_simulation_of_the_fmu_matches_ptctrl(tmp_path, variant, modes, params):
    from fmpy.validation import validate_fmu

    plant = converter_between_torque_sources(variant=variant)
    exported = export_fmu(plant, tmp_path / f"converter_{variant}.fmu", modes=modes, x0=X0)
    assert validate_fmu(str(exported.path)) == []
    # the parameter is changed in FMPy, not at export: parameters are live start values
    fmu = fmpy.simulate_fmu(
        str(exported.path),
        solver="CVode",
        relative_tolerance=RTOL,
        stop_time=T_FINAL,
        output_interval=DT,
        start_values={**TORQUES, **params},
        output=[*SIGNALS, "converter.tau_s"],
    )
    own = simulate(
        plant,
        params,
        TORQUES,
        T_FINAL,
        x0=X0,
        modes=modes,
        dt=DT,
        options=SolverOptions(rtol=RTOL, atol=1e-12),
    )
    assert own.events == ()  # the run stays in the exported mode (the FMU cannot switch)
    assert fmu["time"][-1] == pytest.approx(T_FINAL)
    frame = own.to_dataframe()
    errors, pointwise = {}, {}
    for name in (*SIGNALS, "converter.tau_s"):
        theirs = np.interp(own.t, fmu["time"], fmu[name])
        ours = frame[name].to_numpy()
        errors[name] = _normalised_error(theirs, ours)
        # and sample by sample, away from zero crossings (w_t starts at 0)
        away = np.abs(ours) > 1e-3 * np.max(np.abs(ours))
        pointwise[name] = float(np.max(np.abs(theirs[away] - ours[away]) / np.abs(ours[away])))
    assert all(e < 1e-4 for e in errors.values()), errors
    assert all(e < 1e-4 for e in pointwise.values()), pointwise
    # tight tolerances on both sides give far better than the required 1e-4
    assert max(errors.values()) < 1e-6, errors
    # a real transient, not a resting state: the pump spins up by more than 50 %
    assert frame["converter.w_p"].iloc[-1] > 1.4 * X0["converter.w_p"]


@pytest.fixture(scope="module")
def locked_fmu(tmp_path_factory):
    plant = converter_between_torque_sources()
    path = tmp_path_factory.mktemp("fmu") / "tc_locked.fmu"
    exported = export_fmu(plant, path, modes={"converter.stator": "locked"}, x0=X0)
    return plant, exported


def _instance(exported, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    md = read_model_description(str(exported.path))
    fmu = FMU2Model(
        guid=md.guid,
        unzipDirectory=extract(str(exported.path), unzipdir=str(tmp_path / "unzipped")),
        modelIdentifier=md.modelExchange.modelIdentifier,
        instanceName="test",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    return fmu


def test_fmu_functions_agree_with_the_plant(locked_fmu, tmp_path):
    plant, exported = locked_fmu
    dae = plant.dae({"converter.stator": "locked"})
    vr = exported.value_references
    p = plant.parameter_vector({"converter.r_p": 0.115})
    x = np.array([180.0, 60.0, 0.055])
    u = np.array([90.0, -140.0])
    fmu = _instance(exported, tmp_path)
    fmu.enterInitializationMode()
    fmu.setReal([vr["converter.r_p"]], [0.115])
    fmu.setReal([vr[n] for n in exported.states], list(x))
    fmu.setReal([vr[n] for n in exported.inputs], list(u))
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()

    xdot = np.array(dae.f(x, [], u, p)).ravel()
    der = np.array(fmu.getReal([vr[f"der({n})"] for n in exported.states]))
    np.testing.assert_allclose(der, xdot, rtol=1e-14, atol=1e-12)
    signals = dict(zip(dae.signal_names, np.array(dae.signals(x, [], u, p)).ravel(), strict=True))
    outputs = fmu.getReal([vr[n] for n in exported.outputs])
    np.testing.assert_allclose(outputs, [signals[n] for n in exported.outputs], rtol=1e-14)

    # directional derivatives: columns of the Jacobian of [xdot; y] w.r.t. [x; u]
    xu = ca.vertcat(dae.x, dae.u)
    idx = [dae.signal_names.index(n) for n in exported.outputs]
    jac = ca.Function(
        "jacobian_xu",
        [dae.x, dae.u, dae.p],
        [ca.jacobian(ca.vertcat(dae.ode_expr, dae.signal_expr[idx]), xu)],
    )
    J = np.array(jac(x, u, p))
    unknowns = [vr[f"der({n})"] for n in exported.states] + [vr[n] for n in exported.outputs]
    for k, known in enumerate((*exported.states, *exported.inputs)):
        column = fmu.getDirectionalDerivative(unknowns, [vr[known]], [1.0])
        np.testing.assert_allclose(column, J[:, k], rtol=1e-12, atol=1e-12)

    # FMU state: save, change, restore; and through serialization
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.setReal([vr["pump_torque.tau"]], [0.0])
    assert fmu.getReal([vr["pump_torque.tau"]]) == [0.0]
    fmu.setFMUstate(fmu.deSerializeFMUstate(blob))
    np.testing.assert_array_equal(fmu.getReal([vr[f"der({n})"] for n in exported.states]), der)
    fmu.freeFMUstate(state)

    # parameters are fixed once initialized
    with pytest.raises(Exception, match="fmi2SetReal failed"):
        fmu.setReal([vr["converter.A"]], [0.01])
    fmu.terminate()
    fmu.freeInstance()


def test_model_description_and_archive(locked_fmu):
    from fmpy import read_model_description

    plant, exported = locked_fmu
    dae = plant.dae({"converter.stator": "locked"})
    md = read_model_description(str(exported.path))
    assert md.fmiVersion == "2.0"
    assert md.modelExchange is not None
    assert md.coSimulation is None
    assert md.numberOfEventIndicators == 0
    assert md.guid == exported.guid
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["converter.A"].causality == "parameter"
    assert by_name["converter.A"].unit == "m^2"
    assert by_name["converter.w_p"].unit == "rad/s"
    assert by_name["der(converter.w_p)"].derivative is by_name["converter.w_p"]
    assert by_name["pump_torque.tau"].causality == "input"
    assert by_name["converter.tau_s"].causality == "output"
    assert [d.variable.name for d in md.derivatives] == [f"der({n})" for n in exported.states]
    assert [o.variable.name for o in md.outputs] == list(exported.outputs)
    # dependencies = the Jacobian sparsity of the right-hand side w.r.t. [x; u]
    sparsity = ca.jacobian_sparsity(dae.ode_expr, ca.vertcat(dae.x, dae.u))
    known = (*exported.states, *exported.inputs)
    for row, unknown in enumerate(md.derivatives):
        expected = {known[c] for r, c in zip(*sparsity.get_triplet(), strict=True) if r == row}
        assert {v.name for v in unknown.dependencies} == expected
    assert exported.ignored_guards == ("converter.stator -> free",)
    with zipfile.ZipFile(exported.path) as archive:
        names = set(archive.namelist())
    ident = exported.model_identifier
    assert f"binaries/{exported.platform}/{ident}.so" in names or exported.platform != "linux64"
    assert {"modelDescription.xml", f"sources/{ident}_fmi2.c", f"sources/{ident}_model.c"} <= names


def test_export_is_reproducible(tmp_path):
    plant = converter_between_torque_sources(variant="smooth")
    a = export_fmu(plant, tmp_path / "a" / "tc.fmu")
    b = export_fmu(plant, tmp_path / "b" / "tc.fmu")
    c = export_fmu(plant, tmp_path / "c" / "tc.fmu", params={"converter.A": 0.0105})
    assert a.guid == b.guid != c.guid
    with zipfile.ZipFile(a.path) as za, zipfile.ZipFile(b.path) as zb:
        assert za.read("modelDescription.xml") == zb.read("modelDescription.xml")


def test_export_errors(tmp_path):
    plant = converter_between_torque_sources()
    with pytest.raises(FmuExportError, match=r"must end in \.fmu"):
        export_fmu(plant, tmp_path / "tc.zip")
    with pytest.raises(FmuExportError, match="unknown outputs"):
        export_fmu(plant, tmp_path / "tc.fmu", outputs=["converter.nope"])
    with pytest.raises(FmuExportError, match="unknown inputs"):
        export_fmu(plant, tmp_path / "tc.fmu", inputs={"engine.throttle": 1.0})
    with pytest.raises(ModeError, match="flying"):
        export_fmu(plant, tmp_path / "tc.fmu", modes={"converter.stator": "flying"})
    with pytest.raises(FmuExportError, match="C compiler"):
        export_fmu(plant, tmp_path / "tc.fmu", compiler="/nonexistent/cc")


def test_cli_export_fmu(tmp_path, capsys):
    out = tmp_path / "cli" / "tc_smooth.fmu"
    argv = ["export", "fmu", "--plant", "converter", "--variant", "smooth", "--out", str(out)]
    assert main([*argv, "--x0", "converter.w_p=120", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["fmi_version"] == "2.0"
    assert data["states"] == ["converter.w_p", "converter.w_t", "converter.w_s", "converter.Q"]
    assert data["inputs"] == ["pump_torque.tau", "turbine_torque.tau"]
    assert out.is_file()
    from fmpy import read_model_description

    start = {v.name: v.start for v in read_model_description(str(out)).modelVariables}
    assert float(start["converter.w_p"]) == 120.0
    # a start value that is not a number is malformed usage: exit 2, naming the value
    assert main([*argv[:-1], str(tmp_path / "x.fmu"), "--x0", "converter.w_p=fast"]) == 2
    assert "is not a number" in capsys.readouterr().err
