"""The ptctrl command line: exit codes, one-line errors, params show/validate."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ptctrl
from ptctrl.cli.main import main
from ptctrl.plant.parameters import packaged_parameter_file

DEMO = str(packaged_parameter_file("two_inertia_demo"))


def write(tmp_path: Path, text: str) -> str:
    path = tmp_path / "params.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0
    assert out.strip() == f"ptctrl {ptctrl.__version__}"


def test_help_documents_exit_codes(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0
    assert "exit codes:" in out
    for line in ("0  success", "1  error in the model", "2  usage error"):
        assert line in out
    assert "params" in out


@pytest.mark.parametrize("verb", ["show", "validate"])
def test_subcommand_help_shows_an_example(capsys, verb):
    code, out, _ = run(capsys, "params", verb, "--help")
    assert code == 0
    assert f"example:\n  ptctrl params {verb} params.toml" in out


@pytest.mark.parametrize(
    "argv",
    [[], ["bogus"], ["params"], ["params", "show"], ["params", "show", DEMO, "--frobnicate"]],
)
def test_usage_errors_exit_2(capsys, argv):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert err.count("\n") == 1  # one line: the command, the problem, where to read more
    assert err.startswith("ptctrl")
    assert ": error: " in err
    assert "--help')" in err


def test_params_show_table(capsys):
    code, out, err = run(capsys, "params", "show", DEMO)
    assert code == 0
    assert err == ""
    lines = out.splitlines()
    assert lines[0].split() == ["path", "value", "unit", "origin"]
    rows = {line.split()[0]: line.split() for line in lines[1:]}
    assert rows["J1.J"][:3] == ["J1.J", "0.05", "kg*m^2"]
    assert rows["shaft.d"][:3] == ["shaft.d", "0.5", "N*m*s/rad"]
    assert " ".join(rows["shaft.c"][3:]) == f"{DEMO} [shaft]"


def test_params_show_unknown_unit_column_and_set_origin(tmp_path, capsys):
    path = write(tmp_path, "[J1]\nJ = 0.05\nc = 1.0\n")
    code, out, _ = run(capsys, "params", "show", path, "--set", "J1.c=0.3")
    assert code == 0
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
    assert rows["J1.J"][1:3] == ["0.05", "-"]
    assert rows["J1.c"][1:] == ["0.3", "-", "--set"]


def test_params_set_of_a_parameter_the_file_lacks_is_an_error(tmp_path, capsys):
    path = write(tmp_path, "[J1]\nJ = 0.05\n")
    code, out, err = run(capsys, "params", "show", path, "--set", "J2.J=0.3")
    assert code == 1
    assert out == ""
    assert err.startswith("ptctrl: error: --set J2.J=0.3: unknown parameter 'J2.J'")


def test_params_set_of_a_declared_parameter_not_in_the_file(tmp_path, capsys):
    # the file names the class of the engine: a parameter the class declares may be set
    path = write(tmp_path, '[engine]\ncomponent = "MeanValueEngine"\nw_idle = 78.5\n')
    code, out, _ = run(capsys, "params", "show", path, "--json", "--set", "engine.w_limit=700")
    assert code == 0
    assert json.loads(out) == {"engine.w_idle": 78.5, "engine.w_limit": 700.0}


def test_params_show_a_packaged_file_by_name(capsys):
    code, out, _ = run(capsys, "params", "show", "two_inertia_demo", "--json")
    assert code == 0
    assert json.loads(out) == {"J1.J": 0.05, "J2.J": 0.2, "shaft.c": 500.0, "shaft.d": 0.5}


def test_params_show_json_with_override(capsys):
    code, out, _ = run(capsys, "params", "show", DEMO, "--json", "--set", "J1.J=0.1")
    assert code == 0
    assert json.loads(out) == {"J1.J": 0.1, "J2.J": 0.2, "shaft.c": 500.0, "shaft.d": 0.5}


def test_params_validate_ok(capsys):
    code, out, _ = run(capsys, "params", "validate", DEMO)
    assert code == 0
    assert out.strip() == f"{DEMO}: 4 parameters OK"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('[J1]\ncomponent = "Inertia"\nJ = -1\n', "[J1] J: value -1.0 must be > 0"),
        ("[J1]\nJ = nan\n", "[J1] J: value nan is not finite"),
        ("[J1]\nJ = = 1\n", "malformed TOML"),
        ('[J1]\ncomponent = "Flywheel"\n', "[J1] component: unknown component class"),
    ],
)
def test_params_validate_bad_file_one_line_exit_1(tmp_path, capsys, text, expected):
    path = write(tmp_path, text)
    code, out, err = run(capsys, "params", "validate", path)
    assert code == 1
    assert out == ""
    assert err.count("\n") == 1
    assert err.startswith(f"ptctrl: error: {path}: ")
    assert expected in err


def test_missing_file_exit_1(tmp_path, capsys):
    path = str(tmp_path / "absent.toml")
    for verb in ("show", "validate"):
        code, _, err = run(capsys, "params", verb, path)
        assert code == 1
        assert err == f"ptctrl: error: {path}: parameter file not found\n"


def test_directory_instead_of_file_exit_1(tmp_path, capsys):
    code, _, err = run(capsys, "params", "show", str(tmp_path))
    assert code == 1
    assert err.startswith(f"ptctrl: error: {tmp_path}: cannot read parameter file")


@pytest.mark.parametrize(
    ("option", "code", "expected"),
    [
        ("J1.J", 2, "expected KEY=VALUE"),  # malformed: a usage error
        ("J1.J=x", 2, "not a number"),
        ("J1.J=-2", 1, "must be > 0"),  # well formed, but outside the model: exit 1
    ],
)
def test_bad_set_option(capsys, option, code, expected):
    got, _, err = run(capsys, "params", "show", DEMO, "--set", option)
    assert got == code
    assert "--set" in err
    assert expected in err
    assert err.count("\n") == 1


def test_os_error_from_a_command_is_one_line(capsys, monkeypatch):
    import ptctrl.plant.parameters

    def denied(path):
        raise PermissionError(13, "Permission denied", path)

    # the command imports validate_parameter_file when it runs (lazily, for start-up)
    monkeypatch.setattr(ptctrl.plant.parameters, "validate_parameter_file", denied)
    code, _, err = run(capsys, "params", "validate", "locked.toml")
    assert code == 1
    assert err == "ptctrl: error: locked.toml: Permission denied\n"


def test_installed_console_script():
    exe = shutil.which("ptctrl")
    assert exe is not None, "the ptctrl console script is not installed (pip install -e .)"
    done = subprocess.run([exe, "--version"], capture_output=True, text=True, check=False)
    assert done.returncode == 0
    assert done.stdout.strip() == f"ptctrl {ptctrl.__version__}"
    assert "Traceback" not in done.stderr


def test_python_dash_m_and_exit_code_2():
    done = subprocess.run(
        [sys.executable, "-m", "ptctrl", "params", "frobnicate"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.startswith("ptctrl params: error: ")
    assert "Traceback" not in done.stderr
