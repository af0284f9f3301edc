"""Torque converter characteristic and parameter sensitivity (thesis Figs. 3.4-3.5, 3.13-3.24).

Usage::

    python studies/tc_sensitivity.py --out out/tc-sensitivity [--quick]

A thin wrapper around ``ptctrl.study.run_study("tc-sensitivity", ...)`` (the same as
``ptctrl study run tc-sensitivity``); see :mod:`ptctrl.study.tc_sensitivity` for what it
writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "tc-sensitivity",
        argv,
        description=__doc__ or "",
        quick_help="fewer speed ratios, same outputs",
    )


if __name__ == "__main__":
    raise SystemExit(main())
