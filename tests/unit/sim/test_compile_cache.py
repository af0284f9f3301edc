"""The compile cache (ptctrl.cache): hits load what was built, and leave nothing behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ptctrl import cache
from ptctrl.errors import PtctrlError

pytestmark = pytest.mark.skipif(not cache.compiler_available(), reason="no C compiler")


@pytest.fixture
def folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("PTCTRL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_warm_load_gives_the_same_function_and_leaves_only_the_entries(folder: Path) -> None:
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    fn = ca.Function("h3_cache_fn", [x, p], [ca.sin(x) * p])
    dae = {"x": x, "z": ca.SX(0, 1), "p": p, "ode": -p * x, "alg": ca.SX(0, 1)}
    built = [cache.jit_function(fn), cache.jit_integrator("h3_cache_int", "cvodes", dae, {})]
    assert all(seconds > 0 for _, seconds in built)
    entries = _entries(folder)
    assert len(entries) == 2
    assert all(e.endswith(".casadi") for e in entries)
    # loading writes each embedded binary back to its build folder; the load removes it
    loaded = [cache.jit_function(fn), cache.jit_integrator("h3_cache_int", "cvodes", dae, {})]
    assert [seconds for _, seconds in loaded] == [0.0, 0.0]
    assert _entries(folder) == entries
    args = (np.array([0.3, -1.2]), 2.0)
    assert np.array_equal(np.array(loaded[0][0](*args)), np.array(fn(*args)))
    xf = loaded[1][0](x0=args[0], p=args[1])["xf"]
    assert np.array_equal(np.array(xf), np.array(built[1][0](x0=args[0], p=args[1])["xf"]))


def test_a_background_integrator_is_the_foreground_one(folder: Path) -> None:
    """background_integrator: the VM integrator until the worker is done, then the
    integrator jit_integrator builds, under its key: a later foreground call loads it
    (compiles nothing, adds no entry), and both give the same numbers bit for bit."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    q = ca.sumsqr(x) * p
    dae = {"x": x, "z": ca.SX(0, 1), "p": p, "ode": -p * ca.sin(x), "alg": ca.SX(0, 1)}
    dae["quad"] = q
    opts = {"abstol": 1e-10, "reltol": 1e-8}
    vm = ca.integrator("h3_bg_int", "cvodes", dae, 0.0, 1.0, opts)
    handle = cache.background_integrator(vm, "h3_bg_int", "cvodes", dae, opts)
    compiled = handle.wait()
    assert compiled is not vm
    entries = _entries(folder)
    assert len(entries) == 1
    assert entries[0].startswith("h3_bg_int-")
    assert entries[0].endswith(".casadi")
    fg, seconds = cache.jit_integrator("h3_bg_int", "cvodes", dae, opts)
    assert seconds == 0.0  # a cache hit: the background built the foreground's entry
    assert _entries(folder) == entries
    args = {"x0": np.array([0.3, -1.2]), "p": 2.0}
    ref = vm(**args)
    for fn in (compiled, fg):
        out = fn(**args)
        assert np.array_equal(np.array(out["xf"]), np.array(ref["xf"]))
        assert np.array_equal(np.array(out["qf"]), np.array(ref["qf"]))
    # a second background request is served from the cache at once
    again = cache.background_integrator(vm, "h3_bg_int", "cvodes", dae, opts)
    assert again.result() is not None
    assert _entries(folder) == entries


def test_a_shared_library_is_built_once(folder: Path) -> None:
    x = ca.SX.sym("x", 3)
    fn = ca.Function("h3_cache_lib", [x], [ca.exp(x) - x])
    ext = cache.shared_library_function(fn)
    assert _entries(folder) == [p.name for p in folder.glob("h3_cache_lib-*.so")]
    assert len(_entries(folder)) == 1
    assert cache.shared_library_function(fn) is ext
    v = np.array([0.1, 1.0, -2.0])
    assert np.allclose(np.array(ext(v)), np.array(fn(v)), rtol=1e-15)


def test_the_oldest_entries_go_when_the_folder_passes_its_bound(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder.mkdir(parents=True)
    for k, name in enumerate(("a-1.casadi", "b-2.so", "c-3.casadi")):
        path = folder / name
        path.write_bytes(b"\0" * 400_000)
        os.utime(path, (1000.0 + k, 1000.0 + k))  # written in this order
    monkeypatch.setenv("PTCTRL_CACHE_MAX_MB", "0.9")  # room for two of the three
    removed = cache.enforce_size_bound(keep=folder / "a-1.casadi")
    assert [p.name for p in removed] == ["b-2.so"]  # the oldest but the one kept
    assert _entries(folder) == ["a-1.casadi", "c-3.casadi"]
    info = cache.cache_info()
    assert (info.size_bytes, info.max_bytes, len(info.entries)) == (800_000, 900_000, 2)


def test_a_compile_keeps_the_folder_within_its_bound(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder.mkdir(parents=True)
    old = folder / "old-0.so"
    old.write_bytes(b"\0" * 50_000)
    os.utime(old, (1000.0, 1000.0))
    x = ca.SX.sym("x", 2)
    fn = ca.Function("h3_cache_bound", [x], [ca.cos(x)])
    monkeypatch.setenv("PTCTRL_CACHE_MAX_MB", "0.05")  # 50 kB: the new entry alone
    cache.jit_function(fn)
    names = _entries(folder)
    assert "old-0.so" not in names
    assert len(names) == 1
    assert names[0].startswith("h3_cache_bound")


@pytest.mark.parametrize("value", ["abc", "0", "-5", "inf"])
def test_a_bad_bound_is_named(value: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PTCTRL_CACHE_MAX_MB", value)
    with pytest.raises(PtctrlError, match="PTCTRL_CACHE_MAX_MB"):
        cache.max_cache_bytes()


def test_cache_info_and_clear_on_the_command_line(
    folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ptctrl.cli.main import main

    x = ca.SX.sym("x")
    cache.shared_library_function(ca.Function("h3_cache_cli", [x], [x * x]))
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["entries"] == 1
    assert info["by_kind"][".so"] == 1
    assert info["size_bytes"] == sum(p.stat().st_size for p in folder.iterdir())
    assert main(["cache", "clear"]) == 0
    assert "removed 1 entries" in capsys.readouterr().out
    assert _entries(folder) == []


def _listing(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file under the folder with its size and modification time [ns]."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in folder.rglob("*")
    }


@pytest.mark.parametrize(
    "command",
    [
        # 300 s: the busiest mode earns its compile (powertrain.JIT_AFTER_STEPS, 600
        # steps), in the background, finished at exit
        ["simulate", "--cycle", "udds", "--duration", "300"],
        ["closed-loop", "--cycle", "udds", "--duration", "5", "--controller", "throttle-mpc"],
    ],
    ids=["simulate", "closed-loop"],
)
def test_a_warm_run_writes_nothing_and_compiles_nothing(command: list[str], folder: Path) -> None:
    """The second of two identical runs leaves the cache's listing (names, sizes, times)
    as the first left it and announces no compile."""
    env = {**os.environ, "PTCTRL_CACHE_DIR": str(folder)}
    argv = [sys.executable, "-m", "ptctrl", *command, "--json"]
    first = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    before = _listing(folder)
    assert before  # the first run compiled into this folder
    second = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert "compiling" not in second.stderr
    assert _listing(folder) == before
    if command[0] == "simulate":
        # the first run swapped its compiled mode in (background compile) mid-run, the
        # second had it from the start: the same numbers to the last digit
        fuel = [json.loads(run.stdout)["fuel_g"] for run in (first, second)]
        assert fuel[0] == fuel[1] > 0.0
