"""Every example of every ``ptctrl ... --help`` runs, from a folder that is not the checkout.

The examples are read from the parsers' epilogs (the lines under ``example:`` or
``examples:``), so a new example is tested as soon as it is written. Each runs as a user
would type it (a shell, ``python -m ptctrl`` for ``ptctrl``) in a fresh temporary folder
holding the files the examples name (params.toml, my_trace.csv, ...); paths under /tmp/
are moved into that folder. The quick ones are in the default selection, the rest (whole
drive cycles, studies, reports, FMU builds) are marked slow.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from ptctrl.cli.main import build_parser
from ptctrl.plant.parameters import packaged_parameter_file

#: Examples of these commands take a second or two: default selection. The others
#: (closed cycles and converter characteristics, 4-8 s each; drive cycles, studies,
#: reports, sweeps, FMU builds: minutes) are marked slow.
FAST = ("ptctrl params ", "ptctrl study list", "ptctrl engine equilibrium ", "ptctrl cache ")


def _parsers(parser: argparse.ArgumentParser) -> Iterator[argparse.ArgumentParser]:
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):
                yield from _parsers(sub)


def _examples_of(parser: argparse.ArgumentParser) -> list[str]:
    """The example commands of one parser's epilog (continuation lines joined)."""
    # the epilog of a parser that completes itself on use is set then (engine equilibrium)
    epilog = parser.epilog if parser.epilog is not None else ""
    if not epilog:
        parser.format_help()
        epilog = parser.epilog or ""
    examples: list[str] = []
    inside, current = False, ""
    for line in epilog.splitlines():
        if line.strip() in ("example:", "examples:"):
            inside = True
            continue
        if not inside:
            continue
        text = line.strip()
        if current:  # the line continues the previous one
            current = f"{current[:-1].rstrip()} {text}"
        elif line.startswith("  ptctrl "):
            current = text
        else:
            inside = bool(text)  # a blank line ends the examples
            continue
        if not current.endswith("\\"):
            examples.append(current)
            current = ""
    return examples


def all_examples() -> dict[str, list[str]]:
    """Example commands of every parser, by the parser's ``prog``."""
    return {p.prog: _examples_of(p) for p in _parsers(build_parser())}


EXAMPLES = list(dict.fromkeys(e for examples in all_examples().values() for e in examples))


def _marks(command: str) -> list[pytest.MarkDecorator]:
    return [] if command.startswith(FAST) else [pytest.mark.slow]


def _user_files(folder: Path) -> None:
    """The files the examples name, as a user would have them."""
    shutil.copy(packaged_parameter_file("two_inertia_demo"), folder / "params.toml")
    shutil.copy(packaged_parameter_file("honda_crv_converter"), folder / "converter.toml")
    shutil.copy(packaged_parameter_file("sedan_driveline"), folder / "my_sedan.toml")
    from ptctrl.sweep import packaged_sweep_spec

    shutil.copy(packaged_sweep_spec("converter_blade_angles"), folder / "my_sweep.toml")
    trace = ["time_s,speed_kmh", "0,0", "5,0", "15,30", "30,30", "40,0", "45,0"]
    (folder / "my_trace.csv").write_text("\n".join(trace) + "\n", encoding="utf-8")


@pytest.fixture
def dask_scheduler() -> Iterator[str]:
    """Address of a one-worker local Dask cluster (for the --scheduler example)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1) as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize(
    "command", [pytest.param(e, marks=_marks(e), id=e[len("ptctrl ") :]) for e in EXAMPLES]
)
def test_help_example_runs_outside_the_checkout(command, tmp_path, request):
    _user_files(tmp_path)
    line = command.replace("/tmp/", f"{tmp_path}/")
    if "--scheduler" in line:
        line = line.replace("tcp://10.0.0.5:8786", request.getfixturevalue("dask_scheduler"))
    line = f"'{sys.executable}' -m ptctrl {line[len('ptctrl ') :]}"
    env = dict(os.environ)
    if command.startswith("ptctrl cache "):  # never clear the cache the other tests share
        env["PTCTRL_CACHE_DIR"] = str(tmp_path / "cache")
    done = subprocess.run(
        line, shell=True, cwd=tmp_path, capture_output=True, text=True, check=False, env=env
    )
    assert done.returncode == 0, f"{command}\n{done.stderr[-2000:]}"
    assert "Traceback" not in done.stderr


def test_every_command_has_an_example():
    missing = [prog for prog, examples in all_examples().items() if not examples]
    assert missing == []
    assert len(EXAMPLES) >= 30
    assert all(e.startswith("ptctrl ") for e in EXAMPLES)
