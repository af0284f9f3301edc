"""Every study in the catalogue runs in quick mode and writes what it promises."""

import json

import pytest

from ptctrl.study import all_studies, run_study

pytestmark = pytest.mark.integration


#: Studies whose quick run still takes a minute or more from an empty compile cache (the
#: crank-angle engine's modes and the MPC problems are compiled first); their acceptance
#: points have fast representatives (tests/integration/test_multicycle_short.py,
#: tests/unit/mpc/test_shift_mpc_short.py, tests/unit/engine/test_cycle_sim.py), and the
#: quick runs themselves are in the slow selection.
SLOW_STUDIES = {"launch-multicycle", "mpc-cycles", "engine-dyno"}


def _study_params() -> list:
    return [
        pytest.param(s.name, marks=[pytest.mark.slow] if s.name in SLOW_STUDIES else [])
        for s in all_studies()
    ]


@pytest.mark.parametrize("name", _study_params())
def test_study_runs_quick(tmp_path, name):
    output = run_study(name, tmp_path / name, quick=True, progress=lambda _m: None)
    assert output.files, name
    for path in output.files:
        assert path.is_file(), path
        assert path.stat().st_size > 0, path
    json.dumps(output.summary, default=float)  # the summary is JSON-able


def test_study_list_cli(capsys):
    from ptctrl.cli.main import main

    assert main(["study", "list", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [s["name"] for s in listed] == [s.name for s in all_studies()]


def test_study_wrapper_command_line_writes_the_study(tmp_path, capsys):
    from ptctrl.study import script_main

    out = tmp_path / "tc"
    code = script_main(
        "tc-sensitivity", ["--out", str(out), "--quick"], description="d", quick_help="q"
    )
    assert code == 0
    assert any(out.iterdir())
    assert f"files to {out}" in capsys.readouterr().out
