"""The compiled-code cache: CasADi Functions compiled to C once and kept on disk.

CasADi evaluates expression graphs in a virtual machine; compiled to C, an integrator's
right-hand side (and the Jacobians CVODES/IDAS derive from it) costs about half, the MPC's
stage function 10–30× less. Compiling takes ~0.5 s or more per function, so the result is
stored under a key hashed from the function's serialised expressions, its options and the
CasADi version, and later runs (and the command line) load it without compiling.

Two ways of compiling share the folder, the key scheme and the staging:

* **shell JIT, binary embedded** (:func:`cached_jit_function`, :func:`jit_function`,
  :func:`jit_integrator`): CasADi's ``jit`` options (:func:`jit_options`, ``-O2``) compile
  the generated C and ``jit_serialize="embed"`` puts the binary into the serialised
  function (``<name>-<key>.casadi``). For functions that CasADi builds around the compiled
  parts (integrators, MX chains of integrators): the simulator and the crank-angle engine.
* **shared library** (:func:`shared_library_function`, ``-O1`` by default): the function's
  C source from :class:`casadi.CodeGenerator` compiled to ``<name>-<key>.so`` and loaded as
  a :func:`casadi.external`. For plain SX functions called many times per solve: the MPC.

Either can run in the background (:func:`background_library`, :func:`background_integrator`):
a compiler (or, for an integrator, a worker interpreter) builds the entry while the
caller goes on with the uncompiled function, which gives the same numbers, and swaps
it in when ready; one at a time, on the second core of a 2-core machine, and finished at
interpreter exit so that the next run finds everything.

Everything is built in a temporary folder inside the cache folder (CasADi writes its
generated C into the working directory, so compiling works there) and moved to its final
name by an atomic rename, so parallel runs never read a half-written file; the temporary
folder goes as a whole, and a warm run (everything loaded) writes nothing.

The cache folder is ``$PTCTRL_CACHE_DIR`` or ``~/.cache/ptctrl``; delete it freely
(``ptctrl cache clear``). It is bounded: after each new entry the oldest entries go until
the folder holds at most ``$PTCTRL_CACHE_MAX_MB`` megabytes (default
:data:`DEFAULT_MAX_MB`); ``ptctrl cache info`` (:func:`cache_info`) shows what it holds.
Oldest means first written: a load never touches an entry, so that a warm run writes
nothing, and the eviction order is the order of creation.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from ptctrl.errors import PtctrlError
from ptctrl.progress import check_interrupt, note

__all__ = [
    "DEFAULT_JIT_FLAGS",
    "DEFAULT_MAX_MB",
    "BackgroundIntegrator",
    "BackgroundLibrary",
    "CacheInfo",
    "background_integrator",
    "background_library",
    "build_integrator_request",
    "cache_dir",
    "cache_info",
    "cached_jit_function",
    "cancel_background",
    "clear_cache",
    "compiler_available",
    "enforce_size_bound",
    "finish_background",
    "jit_function",
    "jit_integrator",
    "jit_options",
    "max_cache_bytes",
    "shared_library_function",
]

#: Shared libraries loaded in this process, by cache key (a second load of the same
#: library would only cost time).
_LOADED: dict[str, ca.Function] = {}


def cache_dir() -> Path:
    """Folder of the compiled-code cache (created on use)."""
    root = os.environ.get("PTCTRL_CACHE_DIR") or Path.home() / ".cache" / "ptctrl"
    return Path(root)


#: Default bound of the cache folder [MB]: every compiled function of the two plants, the
#: crank-angle modes and the MPC problems of a full study fit a few times over (~0.3 GB).
DEFAULT_MAX_MB = 2048.0

#: File name endings of the cache's entries.
_ENTRY_SUFFIXES = (".casadi", ".so")


def max_cache_bytes() -> int:
    """Size bound of the cache folder [bytes]: ``$PTCTRL_CACHE_MAX_MB`` or
    :data:`DEFAULT_MAX_MB`.

    Raises
    ------
    PtctrlError
        ``$PTCTRL_CACHE_MAX_MB`` is not a positive number.
    """
    raw = os.environ.get("PTCTRL_CACHE_MAX_MB")
    if raw is None or raw.strip() == "":
        return int(DEFAULT_MAX_MB * 1e6)
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not mb > 0 or mb == float("inf"):
        raise PtctrlError(f"PTCTRL_CACHE_MAX_MB={raw!r}: expected a positive number of megabytes")
    return int(mb * 1e6)


@dataclass(frozen=True)
class CacheInfo:
    """What the cache folder holds.

    Attributes
    ----------
    folder
        The cache folder.
    entries
        Compiled functions: serialised with embedded binaries (``.casadi``) and shared
        libraries (``.so``).
    size_bytes
        Their total size [bytes].
    max_bytes
        The size bound [bytes] (:func:`max_cache_bytes`).
    leftovers
        Temporary build folders (a build in progress, or one killed before it ended).
    """

    folder: Path
    entries: tuple[Path, ...]
    size_bytes: int
    max_bytes: int
    leftovers: tuple[Path, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (sizes in bytes)."""
        by_kind = {s: sum(1 for e in self.entries if e.suffix == s) for s in _ENTRY_SUFFIXES}
        return {
            "folder": str(self.folder),
            "entries": len(self.entries),
            "by_kind": by_kind,
            "size_bytes": self.size_bytes,
            "max_bytes": self.max_bytes,
            "leftovers": len(self.leftovers),
        }


def _entries(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    return [p for p in folder.iterdir() if p.is_file() and p.suffix in _ENTRY_SUFFIXES]


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:  # removed meanwhile by a concurrent run
        return 0


def cache_info() -> CacheInfo:
    """What the cache folder (:func:`cache_dir`) holds; nothing is created or changed."""
    folder = cache_dir()
    entries = sorted(_entries(folder))
    leftovers = (
        sorted(p for p in folder.iterdir() if p.is_dir() and p.name.startswith("tmp"))
        if folder.is_dir()
        else []
    )
    return CacheInfo(
        folder,
        tuple(entries),
        sum(_size(e) for e in entries),
        max_cache_bytes(),
        tuple(leftovers),
    )


def clear_cache() -> CacheInfo:
    """Remove every entry and leftover build folder; returns what was there."""
    info = cache_info()
    for entry in info.entries:
        entry.unlink(missing_ok=True)
    for leftover in info.leftovers:
        shutil.rmtree(leftover, ignore_errors=True)
    _LOADED.clear()
    return info


def enforce_size_bound(keep: Path | None = None) -> list[Path]:
    """Remove the oldest entries until the folder is within :func:`max_cache_bytes`.

    Parameters
    ----------
    keep
        An entry never removed (the one just written, which the caller is loading).

    Returns
    -------
    list[Path]
        The entries removed, oldest first.
    """
    bound = max_cache_bytes()
    entries = [(p, p.stat()) for p in _entries(cache_dir()) if p.exists()]
    total = sum(st.st_size for _, st in entries)
    removed: list[Path] = []
    for path, st in sorted(entries, key=lambda e: (e[1].st_mtime, e[0].name)):
        if total <= bound:
            break
        if keep is not None and path == keep:
            continue
        path.unlink(missing_ok=True)
        total -= st.st_size
        removed.append(path)
    return removed


def compiler_available() -> bool:
    """True when a C compiler for CasADi's shell JIT is on the PATH."""
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


def _compiler() -> str:
    return shutil.which("gcc") or shutil.which("cc") or "cc"


# -- shell JIT, binary embedded in the serialised function ---------------------------------
#: Optimisation flags of the shell JIT unless a caller asks for others.
DEFAULT_JIT_FLAGS = ("-O2",)


def jit_options(
    folder: str, name: str, flags: tuple[str, ...] = DEFAULT_JIT_FLAGS
) -> dict[str, Any]:
    """CasADi options that compile a function's generated C in ``folder`` (shell JIT, ``-O2``).

    The binary is embedded in the serialised function (``jit_serialize="embed"``), so a
    saved function loads without the compiler. Callers that hash their own cache key
    include ``jit_options("", "")["jit_options"]["flags"]`` in it.
    """
    return {
        "jit": True,
        "compiler": "shell",
        "jit_serialize": "embed",
        "jit_cleanup": False,
        "jit_name": name,
        "jit_options": {
            "flags": list(flags),
            "directory": folder + os.sep,
            "verbose": False,
            "cleanup": False,  # the temporary folder goes as a whole
        },
    }


def cached_jit_function(
    name: str,
    key: str,
    build: Callable[[dict[str, Any]], ca.Function],
    flags: tuple[str, ...] = DEFAULT_JIT_FLAGS,
) -> tuple[ca.Function, float]:
    """``build(jit_options)`` once, kept in the cache as ``<name>-<key>.casadi``.

    Parameters
    ----------
    name
        Name of the function (and of its generated C).
    key
        Hash of everything the function depends on: it must change whenever the
        expressions or options do.
    build
        Builds the function with the given JIT options (see :func:`jit_options`); called
        with the working directory in a temporary folder of the cache.
    flags
        Compiler optimisation flags; flags other than :data:`DEFAULT_JIT_FLAGS` are part
        of the file name's key (the default keeps the keys of existing entries).

    Returns
    -------
    (function, compile_time_s)
        ``compile_time_s`` is 0 for a cache hit.
    """
    path = _jit_path(name, key, flags)
    if path.is_file():
        loaded = _load_embedded(path)
        if loaded is not None:
            return loaded, 0.0
        path.unlink(missing_ok=True)  # stale or truncated: rebuild
    t0 = time.perf_counter()
    _announce(name)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        compiled = _jit_build(name, build, flags, Path(tmp), path)
    enforce_size_bound(keep=path)
    return compiled, time.perf_counter() - t0


def _jit_path(name: str, key: str, flags: tuple[str, ...]) -> Path:
    """Where :func:`cached_jit_function` keeps ``name`` under ``key`` (folder created)."""
    if tuple(flags) != DEFAULT_JIT_FLAGS:
        key = hashlib.sha256(f"{key} {' '.join(flags)}".encode()).hexdigest()[:32]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"{name}-{key}.casadi"


def _jit_build(
    name: str,
    build: Callable[[dict[str, Any]], ca.Function],
    flags: tuple[str, ...],
    tmp: Path,
    path: Path,
) -> ca.Function:
    """``build(jit_options)`` in the build folder ``tmp``, saved to ``path`` atomically."""
    # marks a folder in use (see _remove_extracted)
    (tmp / _BUILDING).touch()
    opts = jit_options(str(tmp), name, tuple(flags))
    wrapper = _compiler_wrapper(tmp)
    opts["jit_options"].update(compiler=str(wrapper), linker=str(wrapper))
    # CasADi writes the generated C into the working directory: work in the temp folder
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        compiled = build(opts)
    except RuntimeError:
        # Ctrl-C killed the compiler (CasADi's system() call ignores it meanwhile)
        if wrapper.with_suffix(".running").exists():
            raise KeyboardInterrupt from None
        raise
    finally:
        os.chdir(cwd)
    staging = tmp / path.name
    compiled.save(str(staging))
    staging.replace(path)  # atomic: parallel runs never read a half-written file
    return compiled


def _load_embedded(path: Path) -> ca.Function | None:
    """Load a function with embedded binaries, or ``None`` if it does not load.

    Loading writes each embedded binary back to the folder it was compiled in (the build's
    temporary folder, recreated); once loaded, the binaries are mapped into the process and
    the folder goes again (:func:`_remove_extracted`). A concurrent run doing the same can
    remove the folder before CasADi opens the file, so a failed load is tried once more.
    """
    for _ in range(2):
        try:
            return ca.Function.load(str(path))
        except RuntimeError:
            continue
        finally:
            _remove_extracted(path.parent)
    return None


#: Functions compiled in this process (the progress notes count them).
_COMPILED = [0]


def _announce(name: str) -> None:
    """Say on stderr that a compile starts: it can take from a second to minutes."""
    _COMPILED[0] += 1
    note(f"compiling function {_COMPILED[0]} of this run to C: {name} (once, then cached)")


def _compiler_wrapper(folder: Path) -> Path:
    """A shell script in ``folder`` that runs the C compiler and tells an interrupt apart.

    CasADi runs the compiler through ``system()``, which ignores SIGINT in this process
    while the compiler runs: a Ctrl-C kills only the compiler, and CasADi reports a failed
    compile. The script leaves ``<script>.running`` while the compiler runs and removes it
    when the compiler ends by itself (not of SIGINT), so a file left behind after a
    failure means the compile was interrupted.
    """
    script = folder / "cc.sh"
    running = shlex.quote(str(script.with_suffix(".running")))
    # 130: the compiler died of SIGINT (when the shell itself survives the Ctrl-C)
    script.write_text(
        "#!/bin/sh\n"
        f": > {running}\n"
        f'{shlex.quote(_compiler())} "$@"\n'
        "status=$?\n"
        f"[ $status -eq 130 ] || rm -f {running}\n"
        "exit $status\n"
    )
    script.chmod(0o755)
    return script


#: A file that marks a build folder as in use.
_BUILDING = ".building"
#: Prefix of the binaries CasADi's shell compiler writes (at build and at load).
_SHELL_BINARY = "tmp_casadi_compiler_shell"


def _remove_extracted(folder: Path) -> None:
    """Remove the folders that loading functions with embedded binaries recreated in ``folder``.

    Such a folder holds only extracted binaries (``tmp_casadi_compiler_shell*.so``) and
    the empty C files CasADi's importer opens on load. A build folder always holds more
    (the :data:`_BUILDING` mark, the generated C, object files) and is left alone.
    """
    for entry in folder.iterdir():
        if not (entry.name.startswith("tmp") and entry.is_dir()):
            continue
        try:
            files = list(entry.iterdir())
            binaries = [f for f in files if f.name.startswith(_SHELL_BINARY) and f.suffix == ".so"]
            rest = [f for f in files if f not in binaries]
            leftover = binaries and all(f.suffix == ".c" and f.stat().st_size == 0 for f in rest)
        except OSError:  # removed meanwhile by a concurrent run
            continue
        if leftover:
            shutil.rmtree(entry, ignore_errors=True)


def jit_integrator(
    name: str,
    solver: str,
    dae: dict[str, ca.SX],
    opts: dict[str, Any],
    flags: tuple[str, ...] = DEFAULT_JIT_FLAGS,
) -> tuple[ca.Function, float]:
    """A JIT-compiled integrator of ``dae`` over ``[0, 1]``, from the cache when possible.

    The key hashes the DAE (``x, z, p -> ode, alg, quad``), the solver, its options and
    the CasADi version.

    Returns
    -------
    (integrator, compile_time_s)
        ``compile_time_s`` is 0 for a cache hit.
    """
    key = _integrator_key(_dae_function(dae), solver, opts)
    return cached_jit_function(name, key, _integrator_builder(name, solver, dae, opts), flags)


def _dae_function(dae: dict[str, ca.SX]) -> ca.Function:
    """The DAE ``(x, z, p) -> (ode, alg, quad)`` as one function (hashed, serialised)."""
    return ca.Function(
        "dae",
        [dae["x"], dae["z"], dae["p"]],
        [dae["ode"], dae["alg"], dae.get("quad", ca.SX(0, 1))],
    )


def _integrator_key(fn: ca.Function, solver: str, opts: dict[str, Any]) -> str:
    h = hashlib.sha256()
    h.update(fn.serialize().encode())
    h.update(repr(sorted(opts.items())).encode())
    h.update(solver.encode())
    h.update(ca.__version__.encode())
    return h.hexdigest()[:32]


def _integrator_builder(
    name: str, solver: str, dae: dict[str, ca.SX], opts: dict[str, Any]
) -> Callable[[dict[str, Any]], ca.Function]:
    return lambda jit: ca.integrator(name, solver, dae, 0.0, 1.0, {**opts, **jit})


def jit_function(
    fn: ca.Function, flags: tuple[str, ...] = DEFAULT_JIT_FLAGS
) -> tuple[ca.Function, float]:
    """``fn`` (an SX function) JIT-compiled, from the cache when possible.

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
    return cached_jit_function(
        name,
        h.hexdigest()[:32],
        lambda jit: ca.Function(name, ins, outs, fn.name_in(), fn.name_out(), jit),
        flags,
    )


# -- shared library loaded as an external ---------------------------------------------------
def shared_library_function(fn: ca.Function, *, flags: tuple[str, ...] = ("-O1",)) -> ca.Function:
    """``fn`` as a compiled external, built on first use and cached as ``<name>-<key>.so``.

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
        _announce(fn.name())
        try:
            _build_library(fn, lib, flags)
            enforce_size_bound(keep=lib)
        except (OSError, subprocess.CalledProcessError, RuntimeError):
            check_interrupt()  # the compiler died of a Ctrl-C: stop, do not fall back
            return fn
    return _load_library(key, lib, fn)


def _build_library(fn: ca.Function, lib: Path, flags: tuple[str, ...]) -> None:
    """Generate ``fn``'s C in a temporary folder, compile it and move the library to ``lib``."""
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
        staging.replace(lib)  # atomic (same folder): parallel runs never load half a file


# -- shared library built by a background compiler -----------------------------------------
#: Background compilers allowed at once (one core of a shared 2-core machine).
MAX_BACKGROUND = 1
_RUNNING: list[BackgroundLibrary] = []
_WAITING: list[BackgroundLibrary] = []


class BackgroundLibrary:
    """``fn`` as a compiled external, built by a compiler process while the caller goes on.

    Made by :func:`background_library`. :meth:`result` never blocks: ``None`` while the
    library is queued or compiling, then the loaded external (or ``fn`` itself if the
    compile failed, so a caller that swaps it in loses nothing). The library lands in the
    cache under the same key as :func:`shared_library_function`'s, so a later run loads it
    at once and writes nothing.
    """

    def __init__(self, fn: ca.Function, key: str, lib: Path, flags: tuple[str, ...]) -> None:
        self.function = fn
        self.key = key
        self.lib = lib
        self.flags = flags
        self._proc: subprocess.Popen[bytes] | None = None
        self._tmp: Path | None = None
        self._done: ca.Function | None = None
        #: the process that started the compiler (a forked worker inherits the handle
        #: but not the compiler: it keeps the virtual machine's function)
        self._owner = os.getpid()

    def _start(self) -> None:
        folder = self.lib.parent
        self._tmp = Path(tempfile.mkdtemp(dir=folder))
        (self._tmp / _BUILDING).touch()
        source = self._tmp / f"{self.function.name()}.c"
        cg = ca.CodeGenerator(source.name, {"with_header": False})
        cg.add(self.function)
        cwd = os.getcwd()
        os.chdir(self._tmp)
        try:
            cg.generate()
        finally:
            os.chdir(cwd)
        self._launch(
            self.function.name(),
            [_compiler(), *self.flags, "-fPIC", "-shared", str(source), "-o", "lib.so", "-lm"],
        )

    def _launch(self, what: str, argv: list[str]) -> None:
        """Say what starts compiling (and how many wait), start ``argv`` in the build folder."""
        n_queued = len(_WAITING)
        _announce(f"{what} in the background" + (f", {n_queued} more queued" if n_queued else ""))
        self._proc = subprocess.Popen(
            argv, cwd=self._tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        _RUNNING.append(self)

    def _finish(self, ok: bool) -> None:
        assert self._tmp is not None
        if self in _RUNNING:
            _RUNNING.remove(self)
        try:
            if ok:
                (self._tmp / "lib.so").replace(self.lib)  # atomic (same folder)
                enforce_size_bound(keep=self.lib)
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)
        self._done = _load_library(self.key, self.lib, self.function) if ok else self.function
        _start_waiting()

    def result(self) -> ca.Function | None:
        """The compiled function once ready (``fn`` if compiling failed), else ``None``."""
        if self._done is None and self._owner != os.getpid():
            self._done = self.function
        if self._done is None and self._proc is not None:
            code = self._proc.poll()
            if code is not None:
                self._finish(code == 0)
        return self._done

    def wait(self) -> ca.Function:
        """Block until the compiled function is ready (tests, benchmarks)."""
        if self._done is None and self._owner != os.getpid():
            self._done = self.function
        if self._done is not None:
            return self._done
        if self._proc is None:
            _start_waiting(force=self)
        assert self._proc is not None
        self._proc.wait()
        result = self.result()
        assert result is not None
        return result

    def cancel(self) -> None:
        """Stop the compiler and remove its build folder (at interpreter exit)."""
        if self in _WAITING:
            _WAITING.remove(self)
        if self._proc is not None and self._done is None and self._owner == os.getpid():
            self._proc.kill()
            self._proc.wait()
            if self in _RUNNING:
                _RUNNING.remove(self)
            if self._tmp is not None:
                shutil.rmtree(self._tmp, ignore_errors=True)
            self._done = self.function


class BackgroundIntegrator(BackgroundLibrary):
    """A CVODES/IDAS integrator JIT-compiled by a worker process while the caller goes on.

    Made by :func:`background_integrator`. The worker (this interpreter, started on
    :func:`build_integrator_request`) builds exactly what :func:`jit_integrator` would and
    stores it in the cache under the same key, so the result, and every later run's load,
    is the integrator the foreground compile gives. It waits in the same queue as
    :class:`BackgroundLibrary` (one compiler at a time); until it is ready,
    :meth:`result` gives ``None`` and the caller keeps its virtual-machine integrator
    (``fallback``), which computes the same numbers.
    """

    def __init__(
        self,
        fallback: ca.Function,
        request: dict[str, Any],
        path: Path,
        flags: tuple[str, ...],
    ) -> None:
        super().__init__(fallback, path.stem, path, flags)
        self.request = request

    def _start(self) -> None:
        self._tmp = Path(tempfile.mkdtemp(dir=self.lib.parent))
        (self._tmp / _BUILDING).touch()
        request = self._tmp / "request.json"
        request.write_text(
            json.dumps({**self.request, "flags": list(self.flags), "path": str(self.lib)})
        )
        code = "import sys; from ptctrl.cache import build_integrator_request as b; b(sys.argv[1])"
        self._launch(
            f"{self.request['name']} (integrator)", [sys.executable, "-c", code, str(request)]
        )

    def _finish(self, ok: bool) -> None:
        assert self._tmp is not None
        if self in _RUNNING:
            _RUNNING.remove(self)
        shutil.rmtree(self._tmp, ignore_errors=True)
        loaded = _load_embedded(self.lib) if ok and self.lib.is_file() else None
        if loaded is not None:
            enforce_size_bound(keep=self.lib)
        self._done = self.function if loaded is None else loaded
        _start_waiting()


def background_integrator(
    fallback: ca.Function,
    name: str,
    solver: str,
    dae: dict[str, ca.SX],
    opts: dict[str, Any],
    flags: tuple[str, ...] = DEFAULT_JIT_FLAGS,
) -> BackgroundLibrary:
    """:func:`jit_integrator` without waiting: the integrator from the cache at once, or
    compiled by a worker process in the background (:class:`BackgroundIntegrator`).

    Parameters
    ----------
    fallback
        The integrator the caller uses meanwhile (the same DAE and options, not compiled);
        the result if compiling fails, and at once without a C compiler.
    name, solver, dae, opts, flags
        As for :func:`jit_integrator`. ``opts`` must be JSON data (numbers, strings,
        booleans and lists of them): the worker receives them as such.
    """
    fn = _dae_function(dae)
    path = _jit_path(name, _integrator_key(fn, solver, opts), flags)
    request = {"name": name, "solver": solver, "opts": opts, "dae": fn.serialize()}
    handle = BackgroundIntegrator(fallback, request, path, tuple(flags))
    if not compiler_available():
        handle._done = fallback
    elif path.is_file() and (loaded := _load_embedded(path)) is not None:
        handle._done = loaded
    else:
        _WAITING.append(handle)
        _start_waiting()
    return handle


def build_integrator_request(request_file: str) -> None:
    """The background worker of :class:`BackgroundIntegrator`: build the integrator a
    ``request.json`` describes in the request's folder and save it to its cache path."""
    req = json.loads(Path(request_file).read_text())
    fn = ca.Function.deserialize(req["dae"])
    x, z, p = (fn.sx_in(i) for i in range(3))
    ode, alg, quad = fn.call([x, z, p])
    dae = {"x": x, "z": z, "p": p, "ode": ode, "alg": alg}
    if quad.numel():
        dae["quad"] = quad
    build = _integrator_builder(req["name"], req["solver"], dae, req["opts"])
    folder, path = Path(request_file).parent, Path(req["path"])
    _jit_build(req["name"], build, tuple(req["flags"]), folder, path)


def _start_waiting(force: BackgroundLibrary | None = None, limit: int = MAX_BACKGROUND) -> None:
    while _WAITING and (len(_RUNNING) < limit or force is not None):
        nxt = force if force in _WAITING else _WAITING[0]
        _WAITING.remove(nxt)
        nxt._start()
        if nxt is force:
            force = None


def _load_library(key: str, lib: Path, fn: ca.Function) -> ca.Function:
    try:
        ext = ca.external(fn.name(), str(lib))
    except RuntimeError:
        lib.unlink(missing_ok=True)
        return fn
    _LOADED[key] = ext
    return ext


def _library_key(fn: ca.Function, flags: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    h.update(fn.serialize().encode())
    h.update(ca.__version__.encode())
    h.update(" ".join(flags).encode())
    return f"{fn.name()}-{h.hexdigest()[:24]}"


def background_library(
    fn: ca.Function,
    flags: tuple[str, ...] = ("-O1",),
    prepare: Callable[[ca.Function], ca.Function] | None = None,
) -> BackgroundLibrary:
    """Start compiling ``fn`` to a shared library without waiting for the compiler.

    A library already in the cache (or loaded in this process) is ready at once; otherwise
    its C is generated now and compiled by a compiler process in the background, at most
    :data:`MAX_BACKGROUND` at a time (the others wait their turn). Without a C compiler
    the result is ``fn`` itself, at once.

    Parameters
    ----------
    fn
        A CasADi Function (SX graphs compile best).
    flags
        Compiler optimisation flags (part of the key).
    prepare
        A transformation applied only when the library is built, e.g. merging common
        subexpressions (it must not change the values); its name is part of the key, so a
        cache hit never pays for it.
    """
    key = _library_key(fn, (*flags, prepare.__name__) if prepare is not None else flags)
    folder = cache_dir()
    lib = folder / f"{key}.so"
    handle = BackgroundLibrary(fn, key, lib, flags)
    if key in _LOADED:
        handle._done = _LOADED[key]
    elif not compiler_available():
        handle._done = fn
    elif lib.is_file():
        handle._done = _load_library(key, lib, fn)
    else:
        folder.mkdir(parents=True, exist_ok=True)
        if prepare is not None:
            handle.function = prepare(fn)
        _WAITING.append(handle)
        _start_waiting()
    return handle


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def cancel_background() -> int:
    """Stop every queued and running background compile of this process (a Ctrl-C: the
    user wants the command to end, not the cache to fill); returns how many there were.
    Their build folders go; nothing half-built is stored."""
    handles = [h for h in (*_WAITING, *_RUNNING) if h._owner == os.getpid()]
    for handle in handles:
        handle.cancel()
    return len(handles)


def finish_background() -> int:
    """Wait for every queued and running background compile; returns how many there were.

    Run at interpreter exit, so that what a run started is in the cache for the next run
    (which then compiles nothing and writes nothing). The run no longer needs a core, so
    the queue drains with one compiler per core. A Ctrl-C meanwhile stops the compilers
    and removes their build folders.
    """
    handles = [h for h in (*_RUNNING, *_WAITING) if h._owner == os.getpid()]
    if handles:
        note(f"finishing {len(handles)} background compile(s) for the cache (Ctrl-C skips)")
    try:
        while any(h._done is None for h in handles):
            _start_waiting(limit=_cores())
            for handle in list(_RUNNING):
                handle.result()  # a finished one is loaded, and frees its place
            time.sleep(0.01)
    except KeyboardInterrupt:
        cancel_background()
    return len(handles)


atexit.register(finish_background)
