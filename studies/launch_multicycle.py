"""WOT, uphill and part-load launches with the crank-angle engine in the powertrain, the
mean-value engine overlaid (thesis Figs. 5.5-5.7), and the converter as a filter.

Usage::

    python studies/launch_multicycle.py --out out/launch-multicycle [--quick]

A thin wrapper around the study ``launch-multicycle`` (:mod:`ptctrl.study.launch_multicycle`,
also run by ``ptctrl study run launch-multicycle``); see the module for what it writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "launch-multicycle",
        argv,
        description=__doc__ or "",
        quick_help="2.5 s launches instead of 20 s",
    )


if __name__ == "__main__":
    raise SystemExit(main())
