"""Consecutive engine cycles with different spark advance (thesis Fig. 4.26).

Usage::

    python studies/multi_cycle_spark.py --out out/multi-cycle-spark [--quick]

A thin wrapper around the study ``multi-cycle-spark``
(:mod:`ptctrl.study.multi_cycle_spark`, also run by
``ptctrl study run multi-cycle-spark`` once it is in the catalogue); see the module for what
it writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "multi-cycle-spark",
        argv,
        description=__doc__ or "",
        quick_help="four cycles instead of six",
    )


if __name__ == "__main__":
    raise SystemExit(main())
