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
import sys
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
