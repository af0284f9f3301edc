"""Wiebe a and m identified by least squares and homotopy continuation (thesis §4.4, Fig. 4.49).

Usage::

    python studies/wiebe_identification.py --out out/wiebe-identification [--quick]

A thin wrapper around the study ``wiebe-identification``
(:mod:`ptctrl.study.wiebe_identification`, also run by
``ptctrl study run wiebe-identification`` once it is in the catalogue); see the module for
what it writes.
"""

from __future__ import annotations

from ptctrl.study import script_main


def main(argv: list[str] | None = None) -> int:
    """Parse ``--out`` and ``--quick`` and run the study; returns the exit code."""
    return script_main(
        "wiebe-identification", argv, description=__doc__ or "", quick_help="coarser curves"
    )


if __name__ == "__main__":
    raise SystemExit(main())
