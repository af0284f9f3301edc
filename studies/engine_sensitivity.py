"""Combustion-phase sensitivities to bore and stroke (thesis Figs. 4.50-4.61).

Usage::

    python studies/engine_sensitivity.py --out out/engine-sensitivity [--quick]

A thin wrapper around the study ``engine-sensitivity``
(:mod:`ptctrl.study.engine_sensitivity`, also run by
``ptctrl study run engine-sensitivity`` once it is in the catalogue); see the module for
what it writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study.base import StudyContext
from ptctrl.study.engine_sensitivity import STUDY


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/engine-sensitivity"), help="output folder (created)"
    )
    parser.add_argument("--quick", action="store_true", help="fewer samples")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    output = STUDY.run(StudyContext(out=args.out, quick=args.quick))
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
