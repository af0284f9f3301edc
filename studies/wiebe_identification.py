"""Wiebe a and m identified by least squares and homotopy continuation (thesis §4.4, Fig. 4.49).

Usage::

    python studies/wiebe_identification.py --out out/wiebe-identification [--quick]

A thin wrapper around the study ``wiebe-identification``
(:mod:`ptctrl.study.wiebe_identification`, also run by
``ptctrl study run wiebe-identification`` once it is in the catalogue); see the module for
what it writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study.base import StudyContext
from ptctrl.study.wiebe_identification import STUDY


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/wiebe-identification"), help="output folder (created)"
    )
    parser.add_argument("--quick", action="store_true", help="coarser curves")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    output = STUDY.run(StudyContext(out=args.out, quick=args.quick))
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
