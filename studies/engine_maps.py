"""WOT brake power, BMEP, BSFC, specific NO/CO and FMEP of the crank-angle engine (thesis Figs.
4.31, 4.45-4.48).

Usage::

    python studies/engine_maps.py --out out/engine-maps [--quick]

A thin wrapper around the study ``engine-maps`` (:mod:`ptctrl.study.engine_maps`, also run by
``ptctrl study run engine-maps`` once it is in the catalogue); see the module for what it
writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "engine-maps",
        argv,
        description=__doc__ or "",
        quick_help="three speeds instead of five, shorter runs",
    )


if __name__ == "__main__":
    raise SystemExit(main())
