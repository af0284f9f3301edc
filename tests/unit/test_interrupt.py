"""Ctrl-C stops a command within 2 s with exit 130 and leaves no complete-looking output.

The signal goes to the command's whole process group, as a terminal's Ctrl-C does (a
compiler started by CasADi gets it too). Each test waits for a line on stderr that says
where the command is (a progress line, a compile note) before sending it.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: Longest time from Ctrl-C to exit [s].
LATENCY_S = 2.0


def _interrupt(
    args: list[str], pattern: str, cwd: Path, *, env: dict[str, str] | None = None,
    delay: float = 0.0, command: list[str] | None = None, timeout: float = 600.0,
) -> tuple[int, float, str, str]:  # fmt: skip
    """Run ``ptctrl args``, send SIGINT to its group once stderr matches ``pattern``.

    Returns
    -------
    (exit code, seconds from SIGINT to exit, stdout, stderr)
    """
    full_env = {**os.environ, "PTCTRL_PROGRESS_INTERVAL": "0.2", **(env or {})}
    full_env.pop("PTCTRL_DEBUG", None)
    proc = subprocess.Popen(
        command or [sys.executable, "-m", "ptctrl", *args],
        cwd=cwd,
        env=full_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell gives a command
    )
    assert proc.stderr is not None
    seen = []
    deadline = time.monotonic() + timeout
    try:
        for line in proc.stderr:
            seen.append(line)
            if re.search(pattern, line) or time.monotonic() > deadline:
                break
        else:
            out, err = proc.communicate()
            pytest.fail(f"ended (exit {proc.returncode}) before /{pattern}/:\n{''.join(seen)}")
        time.sleep(delay)
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        latency = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, latency, out, "".join(seen) + err


def _assert_interrupted(code: int, latency: float, stderr: str) -> None:
    assert code == 130, stderr
    assert latency < LATENCY_S, f"exit {latency:.2f} s after Ctrl-C"
    assert stderr.strip().splitlines()[-1] == "ptctrl: interrupted", stderr
    assert "Traceback" not in stderr, stderr
    assert "CasADi" not in stderr, stderr


def test_ctrl_c_during_a_simulation(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code, latency, _, err = _interrupt(
        ["simulate", "--cycle", "udds", "--out", str(out)], r"^simulating: ", tmp_path
    )
    _assert_interrupted(code, latency, err)
    assert not (out / "kpis.json").exists()


#: A run whose every mode compiles in the foreground on entry (CasADi's shell JIT, through
#: system(), which ignores SIGINT while the compiler runs), stopped like the command line.
FOREGROUND_COMPILE = """
import sys
from dataclasses import replace
from ptctrl.cycles import load_cycle
from ptctrl.powertrain import run_cycle, solver_defaults
try:
    run_cycle(load_cycle("udds").segment(0.0, 5.0),
              options=replace(solver_defaults(), jit=True))
except KeyboardInterrupt:
    print("ptctrl: interrupted", file=sys.stderr)
    sys.exit(130)
"""


def test_ctrl_c_during_a_compile(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    code, latency, _, err = _interrupt(
        [],
        r"^compiling function 1 ",
        tmp_path,
        env={"PTCTRL_CACHE_DIR": str(cache)},
        delay=0.3,  # the compiler is running
        command=[sys.executable, "-c", FOREGROUND_COMPILE],
    )
    _assert_interrupted(code, latency, err)
    assert "internal error" not in err
    assert not list(cache.glob("*.casadi")), "a compiled function was stored half-done"


def test_ctrl_c_during_a_background_compile(tmp_path: Path) -> None:
    """The command line's compiles run in the background (a worker process, a compiler):
    they stop with the command, store nothing half-done and leave no build folder."""
    cache, out = tmp_path / "cache", tmp_path / "out"
    code, latency, _, err = _interrupt(
        ["simulate", "--cycle", "udds", "--duration", "300", "--out", str(out)],
        r"^compiling function 1 .*in the background",
        tmp_path,
        env={"PTCTRL_CACHE_DIR": str(cache)},
        delay=0.3,  # the worker is compiling
    )
    _assert_interrupted(code, latency, err)
    assert not (out / "kpis.json").exists()
    assert not list(cache.glob("*.casadi")), "a compiled function was stored half-done"
    assert not [p for p in cache.iterdir() if p.is_dir()], "a build folder was left"


#: An IPOPT solve interrupted: CasADi turns the Ctrl-C into a stopped solve and returns.
IPOPT_LOOP = """
import sys
import casadi as ca
from ptctrl.progress import check_interrupt, interruptible
n = 400
x = ca.SX.sym("x", n)
f = ca.sumsqr(ca.sin(3 * x) * x - 1) + ca.sumsqr(x[1:] - x[:-1] ** 2)
solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f},
                   {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
try:
    with interruptible():
        for k in range(100000):
            solver(x0=ca.DM.rand(n) * 4 - 2)
            check_interrupt()
            if k == 0:
                print("solving", file=sys.stderr, flush=True)
except KeyboardInterrupt:
    print("ptctrl: interrupted", file=sys.stderr)
    sys.exit(130)
"""


def test_ctrl_c_inside_ipopt_surfaces_as_keyboard_interrupt(tmp_path: Path) -> None:
    """The fast stand-in for the closed loop below: IPOPT eats the Ctrl-C, the check sees it."""
    code, latency, _, err = _interrupt(
        [], r"^solving", tmp_path, command=[sys.executable, "-c", IPOPT_LOOP], delay=0.5
    )
    assert code == 130, err
    assert latency < LATENCY_S


def test_ctrl_c_during_an_ipopt_closed_loop(tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ["closed-loop", "--controller", "throttle-mpc", "--solver", "ipopt"]
    args += ["--cycle", "udds", "--start", "20", "--duration", "60", "--horizon", "10"]
    code, latency, _, err = _interrupt([*args, "--out", str(out)], r"^simulating: ", tmp_path)
    _assert_interrupted(code, latency, err)
    assert not (out / "kpis.json").exists()
