"""CasADi's warnings stay off the terminal; a CasADi failure is one line with exit code 1."""

from __future__ import annotations

import io

import casadi as ca

import ptctrl.cli.tc
from ptctrl.cli.main import main
from ptctrl.cli.quiet import CasadiFilter, solver_failure


def _failing_solve(_args: object) -> int:
    """An NLP whose gradient is NaN (warnings), then an ill-posed call (a failure)."""
    x = ca.MX.sym("x")
    options = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
    solver = ca.nlpsol("trim", "ipopt", {"x": x, "f": ca.sqrt(x), "g": x}, options)
    solver(x0=-1.0, lbg=-5.0, ubg=5.0)  # NaN gradient: CasADi warns on stderr
    solver(x0=0.0, lbg=2.0, ubg=-1.0)  # lbg > ubg: CasADi raises
    return 0


def test_warnings_are_dropped_and_the_failure_is_one_line(capsys, monkeypatch):
    monkeypatch.setattr(ptctrl.cli.tc, "run_characteristic", _failing_solve)
    assert main(["tc", "characteristic"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("ptctrl: error: solver failure in function 'trim' (IpoptInterface)")
    assert "LBG[0] <= UBG[0]" in err
    for text in ("CasADi", "WARNING", ".../casadi", "Traceback"):
        assert text not in err


def test_filter_passes_other_text_through_at_once():
    target = io.StringIO()
    stream = CasadiFilter(target)
    for piece in ["CasADi - ", "2026", '-01-01 WARNING("x") [f.cpp:1]\n', "plain ", "line\n"]:
        stream.write(piece)
    stream.write("\r 40%|####      |")  # a progress bar: no newline, shown immediately
    assert target.getvalue() == "plain line\n\r 40%|####      |"
    assert stream.dropped == ['CasADi - 2026-01-01 WARNING("x") [f.cpp:1]']


def test_filter_keeps_a_line_that_only_starts_like_casadi():
    target = io.StringIO()
    stream = CasadiFilter(target)
    stream.write("Ca")
    assert target.getvalue() == ""  # undecided
    stream.write("rdan shaft\n")
    assert target.getvalue() == "Cardan shaft\n"


def test_solver_failure_ignores_other_runtime_errors():
    assert solver_failure(RuntimeError("something else")) is None
    assert solver_failure(ValueError(".../casadi/core/x.cpp")) is None
