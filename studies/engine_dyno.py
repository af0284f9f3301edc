"""The four-cylinder crank-angle engine on a PMDC dynamometer at 3000 rpm WOT (thesis Figs.
4.27-4.30).

Usage::

    python studies/engine_dyno.py --out out/engine-dyno [--quick]

A thin wrapper around the study ``engine-dyno`` (:mod:`ptctrl.study.engine_dyno`, also run by
``ptctrl study run engine-dyno`` once it is in the catalogue); see the module for what it
writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "engine-dyno",
        argv,
        description=__doc__ or "",
        quick_help="shorter run (0.3 s instead of 1 s)",
    )


if __name__ == "__main__":
    raise SystemExit(main())
