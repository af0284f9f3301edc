"""Run ptctrl's benchmarks and print each figure as ``name: value unit``.

Usage::

    python benchmarks/run.py            # every benchmark
    python benchmarks/run.py plant_core # only benchmarks/bench_plant_core.py
    python benchmarks/run.py --quick    # shorter runs, same figures

Each ``benchmarks/bench_<name>.py`` defines ``run(quick: bool) -> Iterable[Figure]``.
Timings are reported next to a baseline measured in the same run (a ratio), because
absolute seconds on a shared 2-core machine mean little.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Figure:
    """One benchmark figure."""

    name: str
    value: float
    unit: str

    def line(self) -> str:
        return f"{self.name}: {self.value:.6g} {self.unit}"


def best_of(fn: Callable[[], object], repeat: int = 3) -> float:
    """Smallest wall time [s] of ``repeat`` calls of ``fn``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


@dataclass(frozen=True)
class ColdRun:
    """A command run in a fresh process on an empty compile cache (:func:`cold_command`)."""

    #: wall time from the start of the process to its exit (or to the timeout) [s]
    wall_s: float
    #: CPU time of the command and every process it waited for (compilers) [s]
    cpu_s: float
    #: largest resident set of any one of those processes [MB]
    peak_rss_mb: float
    #: entries the command left in the cache (compiled functions)
    entries: int
    #: whether it ended by itself within the timeout
    finished: bool
    #: its exit code (``None`` at the timeout) and standard output
    returncode: int | None
    stdout: str


#: Runs the command given on its command line and prints its resource usage (the
#: command's process tree: everything it waited for) as JSON on stderr's last line.
_MEASURE = """
import json, resource, subprocess, sys
code = subprocess.run(sys.argv[1:]).returncode
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"cpu": r.ru_utime + r.ru_stime, "rss": r.ru_maxrss / 1024, "code": code}),
      file=sys.stderr)
"""


def cold_command(argv: list[str], timeout_s: float) -> ColdRun:
    """Run ``python -m ptctrl *argv`` in a fresh process with an empty ``PTCTRL_CACHE_DIR``.

    Stopped (its whole process group) after ``timeout_s`` [s]: a cold start that does not
    finish is reported as such, with the time it was given.
    """
    root = HERE.parent
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PTCTRL_CACHE_DIR": cache, "PYTHONPATH": str(root)}
        cmd = [sys.executable, "-c", _MEASURE, sys.executable, "-m", "ptctrl", *argv]
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        try:
            out, err = proc.communicate(timeout=timeout_s)
            finished = True
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            finished = False
        wall = time.perf_counter() - t0
        entries = sum(1 for p in Path(cache).iterdir() if p.suffix in (".casadi", ".so"))
    cpu, rss, code = float("nan"), float("nan"), None
    if finished and err.strip():
        usage = json.loads(err.strip().splitlines()[-1])
        cpu, rss, code = float(usage["cpu"]), float(usage["rss"]), int(usage["code"])
    return ColdRun(
        wall_s=wall,
        cpu_s=cpu,
        peak_rss_mb=rss,
        entries=entries,
        finished=finished and code == 0,
        returncode=code,
        stdout=out,
    )


def _modules(names: list[str]) -> Iterator[tuple[str, object]]:
    files = sorted(HERE.glob("bench_*.py"))
    wanted = set(names)
    for f in files:
        name = f.stem.removeprefix("bench_")
        if wanted and name not in wanted:
            continue
        spec = importlib.util.spec_from_file_location(f.stem, f)
        module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
        sys.modules[f.stem] = module
        spec.loader.exec_module(module)  # type: ignore[union-attr]
        yield name, module
    missing = wanted - {f.stem.removeprefix("bench_") for f in files}
    if missing:
        raise SystemExit(f"unknown benchmarks: {sorted(missing)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="benchmark names (default: all)")
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    for name, module in _modules(args.names):
        print(f"# {name}", flush=True)
        for fig in module.run(args.quick):  # type: ignore[attr-defined]
            print(fig.line(), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
