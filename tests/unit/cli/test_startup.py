"""The command line starts without the stack: what ``--help``, ``--version`` and
``params validate`` import.

Each case runs ``ptctrl.cli.main.main(argv)`` in a fresh interpreter and reads back
``sys.modules``, so the assertions are on what was imported, not on timings (which vary
by several times on a loaded machine; ``benchmarks/bench_cli_startup.py`` measures
them). ``params validate`` loads the plant, since the component classes' parameter
declarations live in the component modules, and so CasADi and NumPy; nothing above the
plant.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ptctrl.plant.parameters import packaged_parameter_file

#: Runs ``main(argv)`` and prints its exit code and the loaded modules as JSON.
PROBE = """\
import contextlib, io, json, sys
from ptctrl.cli.main import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""

#: Never imported by a command that does not need them.
ABOVE_THE_PLANT = (
    "control",
    "scipy",
    "matplotlib",
    "pandas",
    "ptctrl.sim",
    "ptctrl.linearize",
    "ptctrl.controllers",
    "ptctrl.powertrain",
    "ptctrl.mpc",
    "ptctrl.evaluation",
    "ptctrl.analysis",
    "ptctrl.reports",
    "ptctrl.study",
    "ptctrl.sweep",
    "ptctrl.export",
    "ptctrl.demo",
)
#: Not needed to print help or the version either.
THE_PLANT = ("casadi", "numpy", "ptctrl.plant")

VALIDATE = ["params", "validate", str(packaged_parameter_file("sedan_driveline"))]


def loaded_modules(*argv: str) -> set[str]:
    """The modules ``ptctrl argv`` imported (in a fresh interpreter); asserts exit code 0."""
    done = subprocess.run(
        [sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=True
    )
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["code"] == 0, done.stderr
    return set(report["modules"])


def imported(modules: set[str], packages: tuple[str, ...]) -> list[str]:
    """Those of ``packages`` of which ``modules`` holds the package or a submodule."""
    return [p for p in packages if any(m == p or m.startswith(p + ".") for m in modules)]


@pytest.mark.parametrize("argv", [["--help"], ["--version"]], ids=["help", "version"])
def test_help_and_version_import_neither_the_plant_nor_anything_above(argv):
    modules = loaded_modules(*argv)
    assert imported(modules, ABOVE_THE_PLANT + THE_PLANT) == []


def test_help_registers_every_command_from_light_modules():
    modules = loaded_modules("--help")
    for command in ("demo", "params", "simulate", "study", "tc", "report", "sweep", "export"):
        assert f"ptctrl.cli.{command}" in modules
    assert {"ptctrl.cli.engine", "ptctrl.cli.closed_loop"} <= modules


def test_params_validate_imports_only_the_plant():
    modules = loaded_modules(*VALIDATE)
    assert "ptctrl.plant.parameters" in modules
    assert imported(modules, ABOVE_THE_PLANT) == []


def test_the_probe_sees_a_command_that_needs_the_stack():
    # closed-loop's --controller choices come from the registry: its help loads the MPC
    modules = loaded_modules("closed-loop", "--help")
    assert {"casadi", "ptctrl.mpc", "ptctrl.evaluation"} <= set(
        imported(modules, ABOVE_THE_PLANT + THE_PLANT)
    )
