"""Compiled (JIT) CasADi functions of the cylinder models, cached on disk between runs.

The same scheme as :func:`ptctrl.sim.compiled.compiled_integrator`, for functions that
chain several integrators: the right-hand sides are compiled to C in a temporary folder
inside :func:`ptctrl.sim.compiled.cache_dir` and the serialized function embeds the
binaries (``jit_serialize="embed"``), keyed by a hash of the model's expressions.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable

import casadi as ca

from ptctrl.sim.compiled import cache_dir

__all__ = ["cached_function", "jit_options"]


def jit_options(folder: str, name: str) -> dict:
    """CasADi options that compile a function's generated C in ``folder`` (shell JIT)."""
    return {
        "jit": True,
        "compiler": "shell",
        "jit_serialize": "embed",
        "jit_cleanup": False,
        "jit_name": name,
        "jit_options": {
            "flags": ["-O2"],
            "directory": folder + os.sep,
            "verbose": False,
            "cleanup": False,
        },
    }


def cached_function(
    name: str, key: str, build: Callable[[dict], ca.Function]
) -> tuple[ca.Function, float]:
    """Build ``build(jit_options)`` once and keep it in the compiled-code cache.

    Returns the function and the compile time [s] (0 for a cache hit). ``key`` must
    change whenever the expressions or options do (hash them).
    """
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}-{key}.casadi"
    if path.is_file():
        try:
            return ca.Function.load(str(path)), 0.0
        except RuntimeError:
            path.unlink(missing_ok=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            fn = build(jit_options(tmp, name))
        finally:
            os.chdir(cwd)
        staging = path.with_suffix(f".{os.getpid()}.tmp")
        fn.save(str(staging))
        staging.replace(path)
    return fn, time.perf_counter() - t0
