"""Integrators and functions JIT-compiled to machine code and cached on disk between runs.

CasADi evaluates expression graphs in a virtual machine; compiling the DAE (and the
Jacobians CVODES/IDAS derive from it) to C roughly halves the cost of an integrator call.
Compiling takes ~0.5 s per mode combination, so the compiled integrator is serialised
with its binary embedded (``jit_serialize="embed"``) under a key hashed from the DAE, the
solver, its options and the CasADi version, and loaded from there by later runs.

The cache folder is ``$PTCTRL_CACHE_DIR`` or ``~/.cache/ptctrl``; delete it freely.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca

__all__ = ["cache_dir", "compiled_function", "compiled_integrator", "compiler_available"]


def cache_dir() -> Path:
    """Folder of the compiled-code cache (created on use)."""
    root = os.environ.get("PTCTRL_CACHE_DIR") or Path.home() / ".cache" / "ptctrl"
    return Path(root)


def compiler_available() -> bool:
    """True when a C compiler for CasADi's shell JIT is on the PATH."""
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


def _key(solver: str, dae: dict[str, ca.SX], opts: dict[str, Any]) -> str:
    fn = ca.Function(
        "dae",
        [dae["x"], dae["z"], dae["p"]],
        [dae["ode"], dae["alg"], dae.get("quad", ca.SX(0, 1))],
    )
    h = hashlib.sha256()
    h.update(fn.serialize().encode())
    h.update(repr(sorted(opts.items())).encode())
    h.update(solver.encode())
    h.update(ca.__version__.encode())
    return h.hexdigest()[:32]


def compiled_integrator(
    name: str, solver: str, dae: dict[str, ca.SX], opts: dict[str, Any]
) -> tuple[ca.Function, float]:
    """A JIT-compiled integrator over ``[0, 1]``, from the disk cache when possible.

    Returns
    -------
    (integrator, compile_time_s)
        ``compile_time_s`` is 0 for a cache hit.
    """
    return _cached_build(
        f"{name}-{_key(solver, dae, opts)}",
        name,
        lambda jit: ca.integrator(name, solver, dae, 0.0, 1.0, {**opts, **jit}),
    )


def compiled_function(fn: ca.Function) -> tuple[ca.Function, float]:
    """``fn`` (an SX function) JIT-compiled, from the disk cache when possible.

    For the small functions called at every step and event (guards and their rates, state
    resets), whose evaluation in the virtual machine costs about as much as a short
    integrator call.

    Returns
    -------
    (function, compile_time_s)
        ``compile_time_s`` is 0 for a cache hit.
    """
    h = hashlib.sha256()
    h.update(fn.serialize().encode())
    h.update(ca.__version__.encode())
    name = fn.name()
    ins = [fn.sx_in(i) for i in range(fn.n_in())]
    outs = fn.call(ins)
    return _cached_build(
        f"{name}-{h.hexdigest()[:32]}",
        name,
        lambda jit: ca.Function(name, ins, outs, fn.name_in(), fn.name_out(), jit),
    )


def _cached_build(
    stem: str, name: str, build: Callable[[dict[str, Any]], ca.Function]
) -> tuple[ca.Function, float]:
    """Load ``stem`` from the cache folder, or ``build`` it with the JIT options and store it."""
    import time

    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{stem}.casadi"
    if path.is_file():
        try:
            return ca.Function.load(str(path)), 0.0
        except RuntimeError:
            path.unlink(missing_ok=True)  # stale or truncated: rebuild
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        jit = {
            "jit": True,
            "compiler": "shell",
            "jit_serialize": "embed",
            "jit_cleanup": False,
            "jit_name": name,
            "jit_options": {
                "flags": ["-O2"],
                "directory": tmp + os.sep,
                "verbose": False,
                "cleanup": False,  # the temporary folder goes as a whole
            },
        }
        # CasADi writes the generated C into the working directory: work in the temp folder
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            compiled = build(jit)
        finally:
            os.chdir(cwd)
        staging = path.with_suffix(f".{os.getpid()}.tmp")
        compiled.save(str(staging))
        staging.replace(path)  # atomic: parallel runs never read a half-written file
    return compiled, time.perf_counter() - t0
