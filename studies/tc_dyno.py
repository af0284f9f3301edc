"""Converter dynamometer test, forward to reverse flow (thesis Figs. 3.9-3.12).

Usage::

    python studies/tc_dyno.py --out out/tc-dyno [--quick]

A thin wrapper around ``ptctrl.study.run_study("tc-dyno", ...)`` (the same as
``ptctrl study run tc-dyno``); see :mod:`ptctrl.study.tc_dyno` for what it writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.study import run_study


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out/tc-dyno"), help="output folder (created)"
    )
    parser.add_argument(
        "--quick", action="store_true", help="shorter run (ends at 14 s, after the reversal)"
    )
    args = parser.parse_args(argv)
    output = run_study("tc-dyno", args.out, quick=args.quick)
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
