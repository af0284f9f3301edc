"""WOT brake power, BMEP, BSFC, specific NO/CO and FMEP of the crank-angle engine (thesis Figs.
4.31, 4.45-4.48).

Usage::

    python studies/engine_maps.py --out out/engine-maps [--quick]

A thin wrapper around the study ``engine-maps`` (:mod:`ptctrl.study.engine_maps`, also run by
``ptctrl study run engine-maps`` once it is in the catalogue); see the module for what it
writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study.base import StudyContext
from ptctrl.study.engine_maps import STUDY


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/engine-maps"), help="output folder (created)"
    )
    parser.add_argument(
        "--quick", action="store_true", help="three speeds instead of five, shorter runs"
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    output = STUDY.run(StudyContext(out=args.out, quick=args.quick))
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
