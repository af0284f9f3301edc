"""``ptctrl engine cycle``: JSON keys, plots, errors and exit codes."""

import json

import pytest

from ptctrl.analysis.engine_cycle import JSON_KEYS
from ptctrl.cli.main import main

BASE = ["engine", "cycle", "--rpm", "3000", "--spark-deg-btdc", "30", "--trapped-mass-g", "0.5"]


def test_json_has_exactly_the_issue_keys(capsys):
    assert main([*BASE, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert tuple(data) == JSON_KEYS == (
        "p_max_bar", "theta_p_max_deg_atdc", "T_b_max_K", "imep_gross_bar", "eta_ind_gross",
        "heat_loss_J", "fuel_energy_J", "energy_balance_residual", "T_exhaust_K", "no_ppm",
        "co_ppm",
    )  # fmt: skip
    assert 45 < data["p_max_bar"] < 55
    assert abs(data["energy_balance_residual"]) < 5e-3
    from ptctrl.plant.engine.cylinder.burned_kinetics import kinetics_available

    if kinetics_available():
        assert 2000 < data["no_ppm"] < 6000
        assert data["co_ppm"] > 0


def test_text_output_and_plots(tmp_path, capsys):
    assert main([*BASE, "--burn", "bk", "--burned-gas", "frozen", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "gross IMEP" in out
    for name in (
        "p_v",
        "p_theta",
        "temperatures",
        "mass_fraction_burned",
        "heat_release",
        "torque",
    ):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    assert set(json.loads((tmp_path / "cycle.json").read_text())) == set(JSON_KEYS)


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        # a value outside the option's range is a usage error, caught while parsing
        (["--rpm", "0"], 2, "argument --rpm: 0 [rpm] must be > 0"),
        (["--trapped-mass-g", "0"], 2, "argument --trapped-mass-g: 0 [g] must be > 0"),
        (["--spark-deg-btdc", "-200"], 2, "the spark must fall between IVC and EVO"),
        # a value the model refuses is an error in the model's data
        (["--phi", "2.0"], 1, "phi must be in"),
    ],
)
def test_bad_inputs_exit_with_one_line(args, code, message, capsys):
    argv = list(BASE)
    for key, value in zip(args[::2], args[1::2], strict=True):
        if key in argv:
            argv[argv.index(key) + 1] = value
        else:
            argv += [key, value]
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.startswith("ptctrl engine cycle: error:" if code == 2 else "ptctrl: error:")
    assert message in err
    assert err.count("\n") == 1


def test_usage_error_exits_2(capsys):
    assert main(["engine", "cycle", "--rpm", "3000"]) == 2
