"""``ptctrl demo``: the main job on built-in defaults, written to ``./ptctrl-out/``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ptctrl.cli.options import output_folder

__all__ = ["register"]

EXAMPLE = """\
example:
  ptctrl demo                 # writes ./ptctrl-out/index.html
  ptctrl demo --out /tmp/run --quick
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="run the built-in demonstration and write an HTML index",
        description="Simulate the built-in example rigs and write figures, data and an index page.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--out", type=output_folder, default=Path("ptctrl-out"), help="output folder"
    )
    parser.add_argument("--quick", action="store_true", help="shorter runs (for CI)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ptctrl.demo import run_demo

    summary = run_demo(args.out, quick=args.quick, progress=None if args.json else print)
    if args.json:
        print(json.dumps(summary, indent=2))
    return 0
