"""Converter dynamometer test, forward to reverse flow (thesis Figs. 3.9-3.12).

Usage::

    python studies/tc_dyno.py --out out/tc-dyno [--quick]

A thin wrapper around ``ptctrl.study.run_study("tc-dyno", ...)`` (the same as
``ptctrl study run tc-dyno``); see :mod:`ptctrl.study.tc_dyno` for what it writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "tc-dyno",
        argv,
        description=__doc__ or "",
        quick_help="shorter run (ends at 14 s, after the reversal)",
    )


if __name__ == "__main__":
    raise SystemExit(main())
