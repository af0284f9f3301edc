"""Sweeps: the same table from the local process pool, a Dask LocalCluster and this process;
failures recorded per case; reproducible Monte Carlo; spec validation; the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ptctrl.cli.main import main
from ptctrl.errors import ParameterError, PtctrlError
from ptctrl.linearize import find_operating_point
from ptctrl.plant.converter.benches import converter_between_torque_sources
from ptctrl.sweep import (
    SweepSpecError,
    load_sweep_spec,
    packaged_sweep_spec,
    packaged_sweep_specs,
    parse_sweep_spec,
    run_sweep,
)

pytestmark = pytest.mark.integration

GRID = """\
title = "test grid"
kind = "grid"
task = "converter-characteristic"

[options]
speed_ratios = [0.0, 0.3, 0.6, 0.8, 0.9, 0.95]

[parameters]
"converter.A" = [0.0090, -0.0097, 0.0105]             # the negative area must fail
"converter.alpha_s" = { values = [60.0, 70.0], unit = "deg" }
"""


def _write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _bits(column: pd.Series) -> np.ndarray:
    return np.ascontiguousarray(column.to_numpy(dtype=float)).view(np.int64)


@pytest.fixture(scope="module")
def grid_spec(tmp_path_factory):
    return load_sweep_spec(_write(tmp_path_factory.mktemp("grid"), GRID))


@pytest.fixture(scope="module")
def local_result(grid_spec):
    return run_sweep(grid_spec, workers=2, progress=False)


def test_local_pool_and_dask_local_cluster_give_identical_tables(grid_spec, local_result, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = run_sweep(grid_spec, scheduler=cluster.scheduler_address, progress=False)
    serial = run_sweep(grid_spec, workers=0, progress=False)

    assert (local_result.backend, local_result.workers) == ("local", 2)
    assert (remote.backend, remote.workers) == ("dask", 2)
    assert remote.scheduler.startswith("tcp://")
    for other in (remote, serial):
        pd.testing.assert_frame_equal(local_result.table, other.table, check_exact=True)
        assert list(other.table.columns) == list(local_result.table.columns)
        for name in local_result.table.columns:
            if local_result.table[name].dtype.kind == "f":  # to the last bit, NaN included
                assert np.array_equal(_bits(local_result.table[name]), _bits(other.table[name]))
    a = local_result.write(tmp_path / "local.csv")
    b = remote.write(tmp_path / "dask.csv")
    assert a.read_bytes() == b.read_bytes()


def test_rows_are_in_case_order_with_failures_recorded(grid_spec, local_result):
    table = local_result.table
    assert list(table["case"]) == list(range(6))
    # Cartesian product in file order, last variable fastest; values in SI
    assert list(table["converter.A"]) == [0.0090, 0.0090, -0.0097, -0.0097, 0.0105, 0.0105]
    assert table["converter.alpha_s"].iloc[:2].tolist() == pytest.approx(
        [math.radians(60.0), math.radians(70.0)], rel=1e-15
    )
    failed = table[table["status"] == "failed"]
    assert list(failed["case"]) == [2, 3]
    assert set(failed["error_type"]) == {"ParameterError"}
    assert all("converter.A" in m and "> 0" in m for m in failed["error_message"])
    assert failed[list(local_result.outputs)].isna().all().all()
    ok = table[table["status"] == "ok"]
    assert len(ok) == 4
    assert (ok["error_type"] == "").all()
    assert (ok["error_message"] == "").all()
    assert ok["stall_torque_ratio"].between(1.5, 2.5).all()
    assert ok["coupling_point"].between(0.85, 0.95).all()
    assert (local_result.n_ok, local_result.n_failed) == (4, 2)
    assert local_result.summary()["failures_by_type"] == {"ParameterError": 2}


MONTE_CARLO = """\
kind = "monte_carlo"
task = "converter-characteristic"
samples = 5
seed = {seed}
[options]
speed_ratios = [0.0, 0.5, 0.9, 0.95]
[parameters]
"converter.A" = {{ distribution = "uniform", low = 0.0095, high = 0.0099 }}
"converter.alpha_s" = {{ distribution = "normal", mean = 65.0, std = 1.0, unit = "deg" }}
"""


def test_monte_carlo_is_reproducible_from_its_seed(tmp_path):
    one = load_sweep_spec(_write(tmp_path, MONTE_CARLO.format(seed=7), "a.toml"))
    two = load_sweep_spec(_write(tmp_path, MONTE_CARLO.format(seed=7), "b.toml"))
    other = load_sweep_spec(_write(tmp_path, MONTE_CARLO.format(seed=8), "c.toml"))
    assert one.swept_values() == two.swept_values()
    assert one.swept_values() != other.swept_values()
    # the documented draw: PCG64(seed), variable by variable, converted after drawing
    rng = np.random.default_rng(7)
    area = rng.uniform(0.0095, 0.0099, 5)
    alpha = np.radians(rng.normal(65.0, 1.0, 5))
    cases = one.swept_values()
    assert [c["converter.A"] for c in cases] == area.tolist()
    assert [c["converter.alpha_s"] for c in cases] == pytest.approx(alpha.tolist(), rel=1e-15)
    result = run_sweep(one, workers=0, progress=False)
    assert result.n_ok == 5
    assert result.table["converter.A"].tolist() == area.tolist()


def test_operating_point_task_matches_find_operating_point():
    document = {
        "kind": "grid",
        "task": "trim",
        "options": {
            "modes": {"converter.stator": "locked"},
            "hold": {"converter.w_p": 200.0, "converter.w_t": 0.0},
            "free": ["pump_torque.tau", "turbine_torque.tau"],
            "guess": {"converter.Q": 0.05},
            "outputs": ["pump_torque.tau", "turbine_torque.tau"],
        },
        "parameters": {"converter.w_t": {"values": [0.0, 1000.0], "unit": "rpm"}},
    }
    spec = parse_sweep_spec(document, source="trim.toml")
    result = run_sweep(spec, workers=0, progress=False)
    assert spec.task == "operating-point"
    assert result.n_ok == 2
    assert (result.table["residual"] < 1e-9).all()
    direct = find_operating_point(
        converter_between_torque_sources(),
        modes={"converter.stator": "locked"},
        fix={"converter.w_p": 200.0, "converter.w_t": 1000.0 * math.pi / 30.0},
        free=["pump_torque.tau", "turbine_torque.tau"],
        guess={"converter.Q": 0.05},
    )
    row = result.table.iloc[1]
    assert row["pump_torque.tau"] == pytest.approx(direct["pump_torque.tau"], rel=1e-9)
    assert row["turbine_torque.tau"] == pytest.approx(direct["turbine_torque.tau"], rel=1e-9)


def test_cycle_task_applies_controller_weights():
    document = {
        "kind": "grid",
        "task": "cycle",
        "options": {"cycle": "udds", "duration": 30.0},
        "parameters": {"driver.kp": [0.1, 0.4]},
    }
    result = run_sweep(parse_sweep_spec(document, source="cycle.toml"), workers=0)
    assert result.n_ok == 2, result.failures()["error_message"].tolist()
    rms = result.table["speed_rms_error_kmh"].to_numpy()
    assert np.all(np.isfinite(rms))
    assert rms[0] != rms[1]
    assert (result.table["distance_km"] > 0.0).all()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('kinds = "grid"\n', ["unknown key 'kinds'", "did you mean kind"]),
        ('kind = "sobol"\ntask = "cycle"\n', ["kind:", "'sobol'", "grid, monte_carlo"]),
        (
            'kind = "grid"\ntask = "converter-characteristics"\n',
            ["task:", "did you mean converter-characteristic"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[options]\nwp = 1.0\n'
            '[parameters]\n"converter.A" = [0.01]\n',
            ["[options] unknown option 'wp'", "did you mean w_p"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[parameters]\n'
            '"converter.alfa_t" = [0.1]\n',
            ["[parameters] converter.alfa_t", "did you mean converter.alpha_t"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[parameters]\n'
            '"converter.A" = { values = [] }\n',
            ["[parameters] converter.A", "non-empty list"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[parameters]\n'
            '"converter.A" = { values = [0.01, "big"] }\n',
            ["[parameters] converter.A values[1]", "'big' is not a number"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[parameters]\n'
            '"converter.A" = { values = [0.01], unit = "kg" }\n',
            ["[parameters] converter.A", "kg"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[parameters]\n'
            '"converter.A" = { distribution = "uniform", low = 0.009, high = 0.01 }\n',
            ["[parameters] converter.A", "monte_carlo"],
        ),
        (
            'kind = "monte_carlo"\ntask = "converter-characteristic"\nsamples = 3\n'
            '[parameters]\n"converter.A" = { distribution = "uniform", low = 0.0, high = 1.0 }\n',
            ["missing key 'seed'", "reproducible"],
        ),
        (
            'kind = "monte_carlo"\ntask = "converter-characteristic"\nsamples = 3\nseed = 1\n'
            '[parameters]\n"converter.A" = { distribution = "uniform", low = 0.1, high = 0.0 }\n',
            ["[parameters] converter.A", "low (0.1) must be below high (0.0)"],
        ),
        (
            'kind = "monte_carlo"\ntask = "converter-characteristic"\nsamples = 3\nseed = 1\n'
            '[parameters]\n"converter.A" = { distribution = "lognormal", mean = 0.0, std = 1.0 }\n',
            ["[parameters] converter.A", "unknown distribution 'lognormal'"],
        ),
        (
            'kind = "monte_carlo"\ntask = "converter-characteristic"\nsamples = 0\nseed = 1\n'
            '[parameters]\n"converter.A" = { distribution = "normal", mean = 0.01, std = 0.001 }\n',
            ["samples: must be a positive integer"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\n[fixed]\n"converter.A" = 0.01\n'
            '[parameters]\n"converter.A" = [0.01]\n',
            ["[parameters] converter.A", "also given in [fixed]"],
        ),
        (
            'kind = "grid"\ntask = "converter-characteristic"\noutput = "table.xlsx"\n'
            '[parameters]\n"converter.A" = [0.01]\n',
            ["output:", "'.xlsx'", ".csv"],
        ),
        ('kind = "grid"\ntask = "cycle"\n[options]\ncycle = "nope"\n', ["[options] cycle"]),
        ('kind = "grid"\ntask = "converter-characteristic"\n', ["missing table [parameters]"]),
        ('kind = "grid\n', ["invalid TOML"]),
    ],
)
def test_spec_errors_name_the_file_and_the_key(tmp_path, text, expected):
    path = _write(tmp_path, text, "bad_spec.toml")
    with pytest.raises(SweepSpecError) as info:
        load_sweep_spec(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for part in expected:
        assert part in message
    assert isinstance(info.value, ParameterError)


def test_packaged_examples_are_valid():
    names = packaged_sweep_specs()
    assert {"converter_blade_angles", "converter_tolerances_monte_carlo"} <= set(names)
    grid = load_sweep_spec(packaged_sweep_spec("converter_blade_angles"))
    assert (grid.kind, grid.n_cases) == ("grid", 25)
    mc = load_sweep_spec(packaged_sweep_spec("converter_tolerances_monte_carlo"))
    assert (mc.kind, mc.n_cases, mc.seed) == ("monte_carlo", 200, 20240613)


def test_unreachable_scheduler_is_one_clear_error(grid_spec):
    pytest.importorskip("distributed")
    with pytest.raises(PtctrlError, match="cannot connect to the Dask scheduler"):
        run_sweep(grid_spec, scheduler="tcp://127.0.0.1:9", connect_timeout=0.5)


def test_cli_sweep_writes_the_table_and_prints_json(tmp_path, capsys):
    spec = _write(tmp_path, GRID)
    out = tmp_path / "out" / "table.csv"
    assert main(["sweep", str(spec), "--workers", "0", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["cases"], summary["ok"], summary["failed"]) == (6, 4, 2)
    assert summary["output"] == str(out)
    assert [r["status"] for r in summary["rows"]] == ["ok", "ok", "failed", "failed", "ok", "ok"]
    assert summary["rows"][2]["stall_torque_ratio"] is None
    table = pd.read_csv(out, keep_default_na=False, na_values=[""])
    assert len(table) == 6
    assert list(table["case"]) == list(range(6))
    # the CSV loses nothing: every float reads back to the same bits
    again = run_sweep(load_sweep_spec(spec), workers=0, progress=False).table
    for name in ("converter.A", "converter.alpha_s", "stall_torque_ratio", "coupling_point"):
        assert np.array_equal(_bits(table[name]), _bits(again[name]))

    assert main(["sweep", "no_such_sweep"]) == 1
    err = capsys.readouterr().err
    assert "converter_blade_angles" in err
    assert err.startswith("ptctrl: error:")


def test_parameter_file_and_fixed_values_reach_every_case(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "my_converter.toml").write_text(
        '[converter]\ncomponent = "TorqueConverter"\nr_p = 0.115\nA = 0.0100\n'
    )
    spec = load_sweep_spec(
        _write(
            tmp_path,
            'kind = "grid"\ntask = "converter-characteristic"\nparams = "data/my_converter.toml"\n'
            "[options]\nspeed_ratios = [0.0, 0.5, 0.9, 0.95]\n"
            '[fixed]\n"converter.A" = { value = 101.0, unit = "cm^2" }\n'
            '[parameters]\nw_p = { values = [1500.0, 2000.0], unit = "rpm" }\n',
        )
    )
    assert spec.variable_names == ("w_p",)
    cases = spec.cases()
    assert [c["w_p"] for c in cases] == pytest.approx([50.0 * math.pi, 2000.0 * math.pi / 30])
    assert all(c["converter.r_p"] == 0.115 for c in cases)  # from the parameter file
    assert all(c["converter.A"] == pytest.approx(0.0101, rel=1e-15) for c in cases)  # [fixed]
    table = run_sweep(spec, workers=0).table
    assert list(table.columns[:2]) == ["case", "w_p"]
    assert (table["status"] == "ok").all()
    # the capacity factor K = w_p/sqrt(|tau_p|) does not depend on the pump speed
    k = table["stall_capacity_factor"].to_numpy()
    assert k[0] == pytest.approx(k[1], rel=1e-6)
