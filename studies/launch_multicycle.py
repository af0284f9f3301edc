"""WOT, uphill and part-load launches with the crank-angle engine in the powertrain, the
mean-value engine overlaid (thesis Figs. 5.5-5.7), and the converter as a filter.

Usage::

    python studies/launch_multicycle.py --out out/launch-multicycle [--quick]

A thin wrapper around the study ``launch-multicycle`` (:mod:`ptctrl.study.launch_multicycle`,
also run by ``ptctrl study run launch-multicycle``); see the module for what it writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study.base import StudyContext
from ptctrl.study.launch_multicycle import STUDY


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/launch-multicycle"), help="output folder (created)"
    )
    parser.add_argument("--quick", action="store_true", help="2.5 s launches instead of 20 s")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    output = STUDY.run(StudyContext(out=args.out, quick=args.quick))
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
