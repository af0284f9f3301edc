"""The bad-input catalogue (issue 18): every bad input is named on one line, fast.

Each CLI case runs ``ptctrl.cli.main.main(argv)`` in this process and asserts the exit
code (2: a malformed or out-of-range option; 1: the model or data refuse it; never 3),
that stderr is exactly one line naming the offending option or parameter, that nothing
went to stdout, and that no traceback and no CasADi warning text appears. Every case
fails at validation, before a plant is built or a simulation starts. A few cases run
``python -m ptctrl`` as a user would; the API cases call the public functions.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable

import pytest

from ptctrl.cli.main import main
from ptctrl.errors import OperatingPointError, ParameterError, PtctrlError

#: Text that must never reach a user's terminal on a bad input.
FORBIDDEN = ("Traceback", "CasADi", "casadi", "WARNING", "internal error")

#: Files the cases refer to as {name}; written by the ``files`` fixture.
FILES = {
    "empty": "",
    "metadata_only": 'title = "only metadata"\n',
    "wrong_dimension": '[J1]\ncomponent = "Inertia"\nJ = { value = 1.0, unit = "N*m" }\n',
    "wrong_unit_kind": '[J1]\ncomponent = "Inertia"\nJ = { value = 1.0, unit = "rpm" }\n',
    "unknown_unit": '[J1]\ncomponent = "Inertia"\nJ = { value = 1.0, unit = "furlong" }\n',
    "negative": '[J1]\ncomponent = "Inertia"\nJ = -1\n',
    "malformed": "[J1]\nJ = = 1\n",
    "not_a_number": '[J1]\nJ = "heavy"\n',
    "a_file": "not a folder\n",
    "short_cycle": "time_s,speed_kmh\n0,0\n10,20\n20,0\n",
    "bad_cycle": "time_s,speed_kmh\n0,0\n10,20\n5,0\n",
}

OUT_FILE = "--out={a_file}"
ENGINE = ["engine", "cycle", "--rpm", "3000", "--spark-deg-btdc", "30", "--trapped-mass-g", "0.5"]
EQUILIBRIUM = ["engine", "equilibrium", "--T-K", "2000", "--p-bar", "20"]
CL = ["closed-loop", "--cycle", "udds"]
SIM = ["simulate", "--cycle", "udds"]
TC = ["tc", "characteristic"]
FMU = ["export", "fmu", "--plant", "converter", "--out", "x.fmu"]
SWEEP = ["sweep", "converter_blade_angles"]
REPORT_CL = ["report", "closed-loop", "--out", "{tmp}/cl"]

# (id, argv, exit code, text stderr must contain: the option or parameter)
CLI_CASES: list[tuple[str, list[str], int, str]] = [
    # closed-loop (the cases of the issue first)
    ("cl-dt-0", [*CL, "--dt", "0"], 2, "--dt"),
    ("cl-dt-negative", [*CL, "--dt", "-0.1"], 2, "--dt"),
    ("cl-dt-nan", [*CL, "--dt", "nan"], 2, "--dt"),
    ("cl-dt-too-long", [*CL, "--dt", "5"], 2, "--dt"),
    ("cl-dt-text", [*CL, "--dt", "fast"], 2, "--dt"),
    ("cl-horizon-negative", [*CL, "--horizon", "-3"], 2, "--horizon"),
    ("cl-horizon-0", [*CL, "--horizon", "0"], 2, "--horizon"),
    ("cl-horizon-fraction", [*CL, "--horizon", "2.5"], 2, "--horizon"),
    ("cl-horizon-huge", [*CL, "--horizon", "100000"], 2, "--horizon"),
    ("cl-duration-0", [*CL, "--duration", "0"], 2, "--duration"),
    ("cl-duration-negative", [*CL, "--duration", "-5"], 2, "--duration"),
    ("cl-duration-past-end", [*CL, "--duration", "5000"], 1, "--duration"),
    ("cl-start-negative", [*CL, "--start", "-1"], 2, "--start"),
    ("cl-start-past-end", [*CL, "--start", "2000"], 1, "--start"),
    ("cl-start-plus-duration", [*CL, "--start", "1300", "--duration", "100"], 1, "--duration"),
    ("cl-grade-80", [*CL, "--grade", "80"], 2, "--grade"),
    ("cl-grade-minus-60", [*CL, "--grade", "-60"], 2, "--grade"),
    ("cl-grade-inf", [*CL, "--grade", "inf"], 2, "--grade"),
    ("cl-grade-text", [*CL, "--grade", "steep"], 2, "--grade"),
    ("cl-road-grade-80", [*CL, "--road-grade", "80"], 2, "--road-grade"),
    ("cl-road-grade-nan", [*CL, "--road-grade", "nan"], 2, "--road-grade"),
    ("cl-mass-factor-0", [*CL, "--mass-factor", "0"], 2, "--mass-factor"),
    ("cl-mass-factor-negative", [*CL, "--mass-factor", "-1.2"], 2, "--mass-factor"),
    ("cl-mass-factor-huge", [*CL, "--mass-factor", "5"], 2, "--mass-factor"),
    ("cl-mass-factor-text", [*CL, "--mass-factor", "heavy"], 2, "--mass-factor"),
    ("cl-controller", [*CL, "--controller", "bogus"], 2, "--controller"),
    ("cl-plant", [*CL, "--plant", "steam"], 2, "--plant"),
    ("cl-solver", [*CL, "--solver", "bogus"], 2, "--solver"),
    ("cl-cycle-unknown", ["closed-loop", "--cycle", "nowhere"], 1, "nowhere"),
    ("cl-cycle-missing", ["closed-loop"], 2, "--cycle"),
    ("cl-cycle-not-monotonic", ["closed-loop", "--cycle", "{bad_cycle}"], 1, "time must increase"),
    (
        "cl-short-cycle-duration",
        ["closed-loop", "--cycle", "{short_cycle}", "--duration", "30"],
        1,
        "--duration",
    ),
    ("cl-out-is-a-file", [*CL, OUT_FILE], 2, "--out"),
    ("cl-set-garbage", [*CL, "--set", "garbage"], 2, "--set"),
    ("cl-set-not-a-number", [*CL, "--set", "vehicle.m=heavy"], 2, "--set"),
    ("cl-params-empty", [*CL, "--params", "{empty}"], 1, "empty.toml"),
    ("cl-params-missing", [*CL, "--params", "{tmp}/absent.toml"], 1, "absent.toml"),
    ("cl-params-unknown-name", [*CL, "--params", "nosuchfile"], 1, "nosuchfile"),
    ("cl-params-wrong-dimension", [*CL, "--params", "{wrong_dimension}"], 1, "wrong dimension"),
    ("cl-unknown-option", [*CL, "--speed", "3"], 2, "--speed"),
    # simulate
    ("sim-dt-0", [*SIM, "--dt", "0"], 2, "--dt"),
    ("sim-dt-negative", [*SIM, "--dt", "-1"], 2, "--dt"),
    ("sim-duration-0", [*SIM, "--duration", "0"], 2, "--duration"),
    ("sim-duration-past-end", [*SIM, "--duration", "99999"], 1, "--duration"),
    ("sim-start-nan", [*SIM, "--start", "nan"], 2, "--start"),
    ("sim-engine", [*SIM, "--engine", "diesel"], 2, "--engine"),
    ("sim-out-is-a-file", [*SIM, OUT_FILE], 2, "--out"),
    ("sim-set-no-value", [*SIM, "--set", "vehicle.m="], 2, "--set"),
    ("sim-set-bad-path", [*SIM, "--set", "m=1500"], 2, "--set"),
    ("sim-set-inf", [*SIM, "--set", "vehicle.m=inf"], 2, "--set"),
    ("sim-params-metadata-only", [*SIM, "--params", "{metadata_only}"], 1, "no parameters"),
    # params show / validate
    ("params-validate-empty", ["params", "validate", "{empty}"], 1, "no parameters"),
    ("params-show-empty", ["params", "show", "{empty}"], 1, "no parameters"),
    (
        "params-validate-metadata-only",
        ["params", "validate", "{metadata_only}"],
        1,
        "no parameters",
    ),
    (
        "params-validate-unknown-key",
        ["params", "validate", "two_inertia_demo", "--set", "nothere.x=1"],
        1,
        "nothere.x",
    ),
    (
        "params-show-unknown-key",
        ["params", "show", "two_inertia_demo", "--set", "nothere.x=1"],
        1,
        "nothere.x",
    ),
    (
        "params-show-unknown-name-of-class",
        ["params", "show", "two_inertia_demo", "--set", "J1.Jx=1"],
        1,
        "Jx",
    ),
    (
        "params-show-set-out-of-bounds",
        ["params", "show", "two_inertia_demo", "--set", "J1.J=-2"],
        1,
        "J1.J",
    ),
    ("params-set-garbage", ["params", "show", "two_inertia_demo", "--set", "garbage"], 2, "--set"),
    ("params-set-empty-key", ["params", "show", "two_inertia_demo", "--set", "=1"], 2, "--set"),
    ("params-set-inf", ["params", "validate", "two_inertia_demo", "--set", "J1.J=inf"], 2, "--set"),
    (
        "params-wrong-dimension",
        ["params", "validate", "{wrong_dimension}"],
        1,
        "wrong dimension: expected kg*m^2",
    ),
    ("params-wrong-unit-kind", ["params", "validate", "{wrong_unit_kind}"], 1, "wrong dimension"),
    ("params-unknown-unit", ["params", "validate", "{unknown_unit}"], 1, "unknown unit 'furlong'"),
    ("params-negative", ["params", "validate", "{negative}"], 1, "[J1] J"),
    ("params-malformed", ["params", "validate", "{malformed}"], 1, "malformed TOML"),
    ("params-not-a-number", ["params", "show", "{not_a_number}"], 1, "[J1] J"),
    ("params-missing-file", ["params", "show", "{tmp}/absent.toml"], 1, "absent.toml"),
    ("params-folder", ["params", "show", "{tmp}"], 1, "cannot read parameter file"),
    ("params-no-file", ["params", "validate"], 2, "FILE"),
    # engine cycle / equilibrium
    ("engine-trapped-mass-50g", [*ENGINE[:-1], "50"], 1, "--trapped-mass-g"),
    ("engine-trapped-mass-negative", [*ENGINE[:-1], "-1"], 2, "--trapped-mass-g"),
    ("engine-rpm-20000", ["engine", "cycle", "--rpm", "20000", *ENGINE[4:]], 1, "--rpm"),
    ("engine-rpm-0", ["engine", "cycle", "--rpm", "0", *ENGINE[4:]], 2, "--rpm"),
    (
        "engine-spark-200",
        [*ENGINE[:4], "--spark-deg-btdc", "200", *ENGINE[6:]],
        2,
        "--spark-deg-btdc",
    ),
    ("engine-phi-3", [*ENGINE, "--phi", "3"], 1, "phi"),
    ("engine-phi-0", [*ENGINE, "--phi", "0"], 2, "--phi"),
    ("engine-T-ivc-0", [*ENGINE, "--T-ivc-K", "0"], 2, "--T-ivc-K"),
    ("engine-T-wall-text", [*ENGINE, "--T-wall-K", "warm"], 2, "--T-wall-K"),
    ("engine-burn-duration-0", [*ENGINE, "--burn-duration-deg", "0"], 2, "--burn-duration-deg"),
    ("engine-wiebe-a-0", [*ENGINE, "--wiebe-a", "0"], 2, "--wiebe-a"),
    ("engine-wiebe-m--2", [*ENGINE, "--wiebe-m", "-2"], 2, "--wiebe-m"),
    ("engine-burn-law", [*ENGINE, "--burn", "xx"], 2, "--burn"),
    ("engine-missing-mass", ENGINE[:-2], 2, "--trapped-mass-g"),
    ("engine-out-is-a-file", [*ENGINE, OUT_FILE], 2, "--out"),
    ("engine-no-subcommand", ["engine"], 2, "SUBCOMMAND"),
    ("equilibrium-p-0", [*EQUILIBRIUM[:-1], "0"], 1, "--p-bar"),
    (
        "equilibrium-T-100",
        ["engine", "equilibrium", "--T-K", "100", "--p-bar", "20"],
        1,
        "temperature T",
    ),
    ("equilibrium-phi-5", [*EQUILIBRIUM, "--phi", "5"], 1, "phi"),
    ("equilibrium-T-text", ["engine", "equilibrium", "--T-K", "hot", "--p-bar", "20"], 2, "--T-K"),
    # tc characteristic
    ("tc-w-p-0", [*TC, "--w-p", "0"], 2, "--w-p"),
    ("tc-w-p-above-limiter", [*TC, "--w-p", "1000"], 1, "--w-p"),
    ("tc-w-p-text", [*TC, "--w-p", "fast"], 2, "--w-p"),
    ("tc-params-empty", [*TC, "--params", "{empty}"], 1, "no parameters"),
    ("tc-out-is-a-file", [*TC, OUT_FILE], 2, "--out"),
    # study
    ("study-unknown", ["study", "run", "nosuchstudy", "--out", "{tmp}/st"], 1, "nosuchstudy"),
    ("study-out-is-a-file", ["study", "run", "tc-dyno", OUT_FILE], 2, "--out"),
    ("study-no-out", ["study", "run", "tc-dyno"], 2, "--out"),
    # report
    ("damping-J0-negative", ["report", "damping", "--out", "{tmp}/d", "--J0", "-1"], 2, "--J0"),
    ("damping-J0-name", ["report", "damping", "--out", "{tmp}/d", "--J0", "I_p"], 2, "--J0"),
    ("damping-out-is-a-file", ["report", "damping", OUT_FILE], 2, "--out"),
    ("driveline-out-is-a-file", ["report", "driveline", OUT_FILE], 2, "--out"),
    ("report-cl-duration-0", [*REPORT_CL, "--duration", "0"], 2, "--duration"),
    ("report-cl-duration-past-end", [*REPORT_CL, "--duration", "5000"], 1, "--duration"),
    ("report-cl-controllers", [*REPORT_CL, "--controllers", "bogus"], 1, "--controllers"),
    ("report-cl-start-past-end", [*REPORT_CL, "--start", "99999"], 1, "--start"),
    ("report-cl-mass-factor-0", [*REPORT_CL, "--mass-factor", "0"], 2, "--mass-factor"),
    ("report-cl-road-grade-text", [*REPORT_CL, "--road-grade", "up"], 2, "--road-grade"),
    # sweep
    ("sweep-workers-negative", [*SWEEP, "--workers", "-1"], 2, "--workers"),
    ("sweep-workers-text", [*SWEEP, "--workers", "many"], 2, "--workers"),
    ("sweep-out-suffix", [*SWEEP, "--out", "{tmp}/table.xlsx"], 2, "--out"),
    ("sweep-out-folder", [*SWEEP, "--out", "{tmp}"], 2, "--out"),
    ("sweep-scheduler", [*SWEEP, "--scheduler", "nonsense"], 2, "--scheduler"),
    ("sweep-unknown-spec", ["sweep", "nosuchspec"], 1, "nosuchspec"),
    # export fmu
    ("fmu-out-suffix", [*FMU[:-1], "x.zip"], 2, "--out"),
    ("fmu-x0-text", [*FMU, "--x0", "converter.w_p=fast"], 2, "--x0"),
    ("fmu-input-no-value", [*FMU, "--input", "pump_torque.tau"], 2, "--input"),
    ("fmu-mode-no-value", [*FMU, "--mode", "stator"], 2, "--mode"),
    (
        "fmu-engine",
        ["export", "fmu", "--plant", "powertrain", "--engine", "diesel", "--out", "x.fmu"],
        2,
        "--engine",
    ),
    ("fmu-plant", ["export", "fmu", "--plant", "boat", "--out", "x.fmu"], 2, "--plant"),
    ("fmu-set-garbage", [*FMU, "--set", "garbage"], 2, "--set"),
    # demo and the command itself
    ("demo-out-is-a-file", ["demo", OUT_FILE], 2, "--out"),
    ("no-command", [], 2, "COMMAND"),
    ("unknown-command", ["bogus"], 2, "bogus"),
]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Paths of :data:`FILES` (and ``tmp``, their folder) for the ``{name}`` fields."""
    folder = tmp_path_factory.mktemp("bad_inputs")
    paths = {"tmp": str(folder)}
    for name, text in FILES.items():
        suffix = ".csv" if name.endswith("cycle") else ("" if name == "a_file" else ".toml")
        path = folder / f"{name}{suffix}"
        path.write_text(text, encoding="utf-8")
        paths[name] = str(path)
    return paths


def check_one_line(err: str, names: str) -> None:
    """stderr is one line that names ``names`` and shows no traceback or CasADi text."""
    assert err.endswith("\n"), err
    assert err.count("\n") == 1, err
    assert names in err, err
    for text in FORBIDDEN:
        assert text not in err, err


@pytest.mark.parametrize(
    ("argv", "code", "names"), [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES]
)
def test_cli_bad_input(argv, code, names, files, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # nothing a case writes lands in the checkout
    got = main([arg.format(**files) for arg in argv])
    out, err = capsys.readouterr()
    assert got == code, err
    assert out == ""
    check_one_line(err, names)
    if code == 2:  # a usage error says where to read more
        assert "--help')" in err
    assert not (tmp_path / "x.fmu").exists()


SUBPROCESS_CASES = [
    ("grade-80", ["closed-loop", "--cycle", "udds", "--grade", "80"], 2, "--grade"),
    ("set-garbage", ["params", "show", "two_inertia_demo", "--set", "garbage"], 2, "--set"),
    ("rpm-20000", ["engine", "cycle", "--rpm", "20000", *ENGINE[4:]], 1, "--rpm"),
]


@pytest.mark.parametrize(
    ("argv", "code", "names"),
    [c[1:] for c in SUBPROCESS_CASES],
    ids=[c[0] for c in SUBPROCESS_CASES],
)
def test_bad_input_as_a_user_runs_it(argv, code, names, tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "ptctrl", *argv],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
        timeout=120,
    )
    assert done.returncode == code, done.stderr
    assert done.stdout == ""
    check_one_line(done.stderr, names)


# -- the Python API -------------------------------------------------------------------------
def _inertia_plant():
    from ptctrl.plant import PlantBuilder
    from ptctrl.plant.library import Inertia, TorqueSource

    b = PlantBuilder()
    source, inertia = b.add(TorqueSource("T")), b.add(Inertia("J"))
    b.connect(source.flange, inertia.flange_a)
    return b.build()


def _simulate(**kwargs: object) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.sim import simulate

        arguments = {"inputs": {"T.tau": 1.0}, **kwargs}
        return simulate(_inertia_plant(), **arguments)  # type: ignore[arg-type]

    return call


def _load(name: str) -> Callable[[dict[str, str]], object]:
    def call(paths: dict[str, str]) -> object:
        from ptctrl.plant.parameters import load_parameters

        return load_parameters(paths[name])

    return call


def _engine_cycle(**kwargs: object) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.analysis.engine_cycle import engine_cycle

        return engine_cycle(**kwargs)  # type: ignore[arg-type]

    return call


def _raise_trim_failure() -> object:
    point = {f"x{i}": float(i) for i in range(500)}  # a large best point: not in the text
    raise OperatingPointError("operating point of mode {} did not converge", point)


def _segment(start: float, duration: float) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.cycles import load_cycle

        return load_cycle("udds").segment(start, duration)

    return call


def _set_option(text: str) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.plant.parameters import parse_set_option

        return parse_set_option(text)

    return call


def _equilibrium(T: float, p: float, phi: float) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.plant.engine.emissions.equilibrium import equilibrium_dict

        return equilibrium_dict(T, p, phi)

    return call


def _parameter_set(values: dict) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.plant.parameters import ParameterSet

        return ParameterSet(values)

    return call


def _cycle(name: str) -> Callable[[], object]:
    def call() -> object:
        from ptctrl.cycles import load_cycle

        return load_cycle(name)

    return call


# (id, call (optionally taking the files), error class, text the message must contain)
API_CASES: list[tuple[str, Callable[..., object], type[Exception], str]] = [
    ("simulate-params-list", _simulate(params=[("J.J", 1.0)]), ParameterError, "params"),
    ("simulate-params-text", _simulate(params="J.J=1"), ParameterError, "params"),
    ("simulate-inputs-list", _simulate(inputs=[("T.tau", 1.0)]), ParameterError, "inputs"),
    ("simulate-x0-list", _simulate(x0=[0.0]), ParameterError, "x0"),
    (
        "simulate-unknown-parameter",
        _simulate(params={"J.nothere": 1.0}),
        ParameterError,
        "J.nothere",
    ),
    ("simulate-negative-inertia", _simulate(params={"J.J": -1.0}), ParameterError, "J.J"),
    ("simulate-t-final-0", _simulate(t_final=0.0), PtctrlError, "t_final"),
    ("simulate-dt-0", _simulate(dt=0.0), PtctrlError, "dt"),
    (
        "simulate-unknown-input",
        _simulate(inputs={"T.tau": 1.0, "bogus": 1.0}),
        PtctrlError,
        "bogus",
    ),
    ("trim-failure-is-a-sentence", _raise_trim_failure, OperatingPointError, "did not converge"),
    ("load-wrong-dimension", _load("wrong_dimension"), ParameterError, "wrong dimension"),
    ("load-unknown-unit", _load("unknown_unit"), ParameterError, "furlong"),
    ("parameter-set-bad-path", _parameter_set({"J1": 1.0}), ParameterError, "J1"),
    ("parameter-set-nan", _parameter_set({"J1.J": float("nan")}), ParameterError, "J1.J"),
    ("engine-cycle-rpm-negative", _engine_cycle(rpm=-1.0), ParameterError, "engine speed"),
    ("engine-cycle-phi", _engine_cycle(phi=3.0), ParameterError, "phi"),
    ("cycle-unknown", _cycle("nowhere"), PtctrlError, "nowhere"),
    ("cycle-segment-duration-0", _segment(0.0, 0.0), PtctrlError, "duration"),
    ("set-option-garbage", _set_option("garbage"), ParameterError, "garbage"),
    ("equilibrium-T", _equilibrium(100.0, 1e5, 1.0), ParameterError, "T = 100 K"),
]


@pytest.mark.parametrize(
    ("call", "error", "names"), [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES]
)
def test_api_bad_input(call, error, names, files):
    with pytest.raises(error) as caught:
        call(files) if call.__code__.co_argcount else call()
    text = str(caught.value)
    assert "\n" not in text
    assert names in text
    assert not text.startswith("("), text  # a sentence, not the tuple of the arguments
    assert len(text) < 600, text


def test_catalogue_size():
    assert len(CLI_CASES) + len(SUBPROCESS_CASES) + len(API_CASES) >= 60
    assert len({c[0] for c in CLI_CASES}) == len(CLI_CASES)


def test_engine_choices_are_the_powertrains():
    from ptctrl.cli.export import ENGINES
    from ptctrl.powertrain import ENGINES as POWERTRAIN_ENGINES

    assert ENGINES == tuple(POWERTRAIN_ENGINES)
