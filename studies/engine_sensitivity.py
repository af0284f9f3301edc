"""Combustion-phase sensitivities to bore and stroke (thesis Figs. 4.50-4.61).

Usage::

    python studies/engine_sensitivity.py --out out/engine-sensitivity [--quick]

A thin wrapper around the study ``engine-sensitivity``
(:mod:`ptctrl.study.engine_sensitivity`, also run by
``ptctrl study run engine-sensitivity`` once it is in the catalogue); see the module for
what it writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "engine-sensitivity", argv, description=__doc__ or "", quick_help="fewer samples"
    )


if __name__ == "__main__":
    raise SystemExit(main())
