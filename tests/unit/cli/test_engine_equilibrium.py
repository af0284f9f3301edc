"""``ptctrl engine equilibrium``: JSON and table output, bad values, usage errors, help."""

from __future__ import annotations

import json

import pytest

from ptctrl.cli.main import build_parser, main
from ptctrl.errors import ParameterError
from ptctrl.plant.engine.emissions.equilibrium import PHI_RANGE, T_RANGE, equilibrium_dict
from ptctrl.plant.engine.emissions.thermo_data import SPECIES


def test_prints_the_mole_fractions_as_json(capsys):
    argv = ["engine", "equilibrium", "--T-K", "2600", "--p-bar", "50", "--phi", "1.0", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == list(SPECIES)
    ref = equilibrium_dict(2600.0, 50e5, 1.0)
    for s in SPECIES:
        assert out[s] == pytest.approx(ref[s], rel=1e-14)


def test_prints_a_table(capsys):
    assert main(["engine", "equilibrium", "--T-K", "2200", "--p-bar", "20"]) == 0
    text = capsys.readouterr().out
    assert "phi = 1" in text
    for s in SPECIES:
        assert f"\n{s} " in text


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--T-K", "-10", "--p-bar", "20"], "T = -10 K"),
        (["--T-K", "2000", "--p-bar", "0"], "--p-bar 0"),
        (["--T-K", "2000", "--p-bar", "20", "--phi", "2"], "phi = 2"),
    ],
)
def test_bad_values_raise_parameter_error(argv, match):
    args = build_parser().parse_args(["engine", "equilibrium", *argv])
    with pytest.raises(ParameterError, match=match):
        args.func(args)


def test_bad_value_is_one_line_and_exit_code_1(capsys):
    assert main(["engine", "equilibrium", "--T-K", "2000", "--p-bar", "0"]) == 1
    err = capsys.readouterr().err
    assert err == "ptctrl: error: engine equilibrium: --p-bar 0 must be > 0\n"


def test_missing_option_is_a_usage_error(capsys):
    assert main(["engine", "equilibrium", "--T-K", "2000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ptctrl engine equilibrium: error: ")
    assert "--p-bar" in err


def test_help_quotes_the_accepted_ranges(capsys):
    assert main(["engine", "equilibrium", "--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:\n  ptctrl engine equilibrium --T-K 2600 --p-bar 50 --phi 1.0" in out
    assert f"T in K ({T_RANGE[0]:g}-{T_RANGE[1]:g})" in out
    assert f"({PHI_RANGE[0]:g}-{PHI_RANGE[1]:g})." in out
