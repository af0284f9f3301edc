"""The progress reporter (ptctrl.progress): its text, its rate limit, quiet, and the CLI."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from ptctrl import progress
from ptctrl.progress import Progress, check_interrupt, interruptible, note, set_quiet


class Clock:
    """A clock the test moves by hand [s]."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture(autouse=True)
def _loud() -> Iterator[None]:
    previous = set_quiet(False)
    yield
    set_quiet(previous)


def _bar(stream: io.StringIO, clock: Clock, *, tty: bool, interval: float) -> Progress:
    return Progress(100, "simulating", unit="s", stream=stream, tty=tty, interval=interval,
                    clock=clock)  # fmt: skip


def test_plain_lines_are_sparse_and_end_with_a_summary() -> None:
    stream, clock = io.StringIO(), Clock()
    with _bar(stream, clock, tty=False, interval=5.0) as bar:
        for t in range(1, 21):  # 20 updates over 20 s: one line every 5 s
            clock.t = float(t)
            bar.update(5.0 * t)
        clock.t = 20.5
    assert stream.getvalue().splitlines() == [
        "simulating: 25% (25 of 100 s)",
        "simulating: 50% (50 of 100 s)",
        "simulating: 75% (75 of 100 s)",
        "simulating: 100% (100 of 100 s)",
        "simulating: done (100 s in 20.5 s)",
    ]


def test_a_short_run_prints_nothing() -> None:
    stream, clock = io.StringIO(), Clock()
    with _bar(stream, clock, tty=False, interval=5.0) as bar:
        for t in range(40):
            clock.t = 0.1 * t
            bar.update(2.5 * t)
    assert stream.getvalue() == ""


def test_terminal_bar_is_redrawn_at_most_every_interval_and_erased() -> None:
    stream, clock = io.StringIO(), Clock()
    bar = _bar(stream, clock, tty=True, interval=0.2)
    for k in range(1, 11):  # every 0.05 s: a redraw every 4th update
        clock.t = 0.05 * k + 1e-9
        bar.update(10.0 * k)
    draws = stream.getvalue().split("\r")[1:]
    assert len(draws) == 2
    assert draws[0] == "simulating: [##########--------------] 40% (40 of 100 s)\x1b[K"
    assert draws[1] == "simulating: [###################-----] 80% (80 of 100 s)\x1b[K"
    bar.close()
    assert stream.getvalue().endswith("\r\x1b[K")
    assert "\n" not in stream.getvalue()


def test_quiet_and_nested_bars_are_silent() -> None:
    stream, clock = io.StringIO(), Clock()
    set_quiet(True)
    with _bar(stream, clock, tty=False, interval=0.0) as bar:
        clock.t = 1.0
        bar.update(50)
    set_quiet(False)
    with _bar(stream, clock, tty=False, interval=0.0) as outer:
        inner = _bar(stream, clock, tty=False, interval=0.0)
        clock.t = 2.0
        inner.update(50)
        inner.close()
        outer.update(10)
    assert stream.getvalue().splitlines()[0] == "simulating: 10% (10 of 100 s)"


def test_note_prints_a_line_unless_quiet(capsys: pytest.CaptureFixture[str]) -> None:
    note("compiling function 1 of this run to C: sim")
    set_quiet(True)
    note("hidden")
    assert capsys.readouterr().err == "compiling function 1 of this run to C: sim\n"


def _eaten_interrupt() -> None:
    """A Ctrl-C caught and dropped, as CasADi does inside IPOPT."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
    except KeyboardInterrupt:
        pass


def _interrupted_then_checked() -> None:
    with interruptible():
        _eaten_interrupt()
        assert progress.interrupt_seen()
        check_interrupt()
        pytest.fail("not interrupted")


def _interrupted_then_failed() -> None:
    with interruptible():
        _eaten_interrupt()
        raise RuntimeError("rhs failed: KeyboardInterrupt")  # CVODES after a Ctrl-C


def test_an_interrupt_a_solver_ate_is_raised_at_the_next_check() -> None:
    with pytest.raises(KeyboardInterrupt):
        _interrupted_then_checked()
    assert not progress.interrupt_seen()
    check_interrupt()  # cleared on exit


def test_a_failure_after_an_interrupt_is_an_interrupt() -> None:
    with pytest.raises(KeyboardInterrupt):
        _interrupted_then_failed()


def test_cli_simulate_reports_progress_on_stderr_only(tmp_path: Path) -> None:
    env = {**os.environ, "PTCTRL_PROGRESS_INTERVAL": "0"}
    command = [sys.executable, "-m", "ptctrl", "simulate", "--cycle", "udds", "--duration", "5"]
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert any(line.startswith("simulating: ") and "of 5 s)" in line for line in lines)
    assert lines[-1].startswith("simulating: done (5 s in ")
    assert "simulating" not in done.stdout
    done = subprocess.run([*command, "--json"], cwd=tmp_path, env=env, capture_output=True,
                          text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "simulating" not in done.stderr
    assert json.loads(done.stdout)["cycle"] == "udds[0+5s]"
