"""Torque converter characteristic and parameter sensitivity (thesis Figs. 3.4-3.5, 3.13-3.24).

Usage::

    python studies/tc_sensitivity.py --out out/tc-sensitivity [--quick]

A thin wrapper around ``ptctrl.study.run_study("tc-sensitivity", ...)`` (the same as
``ptctrl study run tc-sensitivity``); see :mod:`ptctrl.study.tc_sensitivity` for what it
writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study import run_study


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/tc-sensitivity"), help="output folder (created)"
    )
    parser.add_argument("--quick", action="store_true", help="fewer speed ratios, same outputs")
    args = parser.parse_args(argv)
    output = run_study("tc-sensitivity", args.out, quick=args.quick)
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
