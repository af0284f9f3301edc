"""CasADi Functions compiled to shared libraries once and cached on disk.

CasADi evaluates SX graphs in a virtual machine; the MPC's stage function (RK4 over the
mean-value engine and the converter, with its Jacobians) runs 10–30× faster as C. The
generated library is stored under :func:`ptctrl.sim.compiled.cache_dir` keyed by a hash of
the serialised function and the CasADi version, so later runs (and the CLI) load it
without compiling.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

from ptctrl.sim.compiled import cache_dir, compiler_available

__all__ = ["compiled_function"]

_LOADED: dict[str, ca.Function] = {}


def _compiler() -> str:
    return shutil.which("gcc") or shutil.which("cc") or "cc"


def compiled_function(fn: ca.Function, *, flags: tuple[str, ...] = ("-O1",)) -> ca.Function:
    """``fn`` as a compiled external, built on first use and cached on disk.

    Falls back to ``fn`` itself when no C compiler is found or compiling fails (the
    virtual machine gives the same numbers, only slower).

    Parameters
    ----------
    fn
        A CasADi Function (SX graphs compile best).
    flags
        Compiler optimisation flags.
    """
    if not compiler_available():
        return fn
    h = hashlib.sha256()
    h.update(fn.serialize().encode())
    h.update(ca.__version__.encode())
    h.update(" ".join(flags).encode())
    key = f"{fn.name()}-{h.hexdigest()[:24]}"
    if key in _LOADED:
        return _LOADED[key]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"{key}.so"
    if not lib.is_file():
        try:
            _build(fn, lib, flags)
        except (OSError, subprocess.CalledProcessError, RuntimeError):
            return fn
    try:
        ext = ca.external(fn.name(), str(lib))
    except RuntimeError:
        lib.unlink(missing_ok=True)
        return fn
    _LOADED[key] = ext
    return ext


def _build(fn: ca.Function, lib: Path, flags: tuple[str, ...]) -> float:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        source = Path(tmp) / f"{fn.name()}.c"
        cg = ca.CodeGenerator(source.name, {"with_header": False})
        cg.add(fn)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            cg.generate()
        finally:
            os.chdir(cwd)
        staging = Path(tmp) / "lib.so"
        subprocess.run(
            [_compiler(), *flags, "-fPIC", "-shared", str(source), "-o", str(staging), "-lm"],
            check=True,
            capture_output=True,
        )
        staging.replace(lib.with_suffix(f".{os.getpid()}.tmp"))
        lib.with_suffix(f".{os.getpid()}.tmp").replace(lib)  # atomic for parallel runs
    return time.perf_counter() - t0
