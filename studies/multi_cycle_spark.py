"""Consecutive engine cycles with different spark advance (thesis Fig. 4.26).

Usage::

    python studies/multi_cycle_spark.py --out out/multi-cycle-spark [--quick]

A thin wrapper around the study ``multi-cycle-spark``
(:mod:`ptctrl.study.multi_cycle_spark`, also run by
``ptctrl study run multi-cycle-spark`` once it is in the catalogue); see the module for what
it writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study.base import StudyContext
from ptctrl.study.multi_cycle_spark import STUDY


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/multi-cycle-spark"), help="output folder (created)"
    )
    parser.add_argument("--quick", action="store_true", help="four cycles instead of six")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    output = STUDY.run(StudyContext(out=args.out, quick=args.quick))
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
