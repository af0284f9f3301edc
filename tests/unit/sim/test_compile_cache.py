"""The compile cache (ptctrl.cache): hits load what was built, and leave nothing behind."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ptctrl import cache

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


def test_a_shared_library_is_built_once(folder: Path) -> None:
    x = ca.SX.sym("x", 3)
    fn = ca.Function("h3_cache_lib", [x], [ca.exp(x) - x])
    ext = cache.shared_library_function(fn)
    assert _entries(folder) == [p.name for p in folder.glob("h3_cache_lib-*.so")]
    assert len(_entries(folder)) == 1
    assert cache.shared_library_function(fn) is ext
    v = np.array([0.1, 1.0, -2.0])
    assert np.allclose(np.array(ext(v)), np.array(fn(v)), rtol=1e-15)
