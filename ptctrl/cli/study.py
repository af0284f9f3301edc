"""``ptctrl study list`` and ``ptctrl study run NAME``."""

from __future__ import annotations

import argparse
import json

from ptctrl.cli.common import add_parameter_options, parameter_overrides
from ptctrl.cli.options import output_folder

__all__ = ["register"]

EXAMPLE = """\
examples:
  ptctrl study list
  ptctrl study run tc-sensitivity --out out/tc-sensitivity
  ptctrl study run tc-dyno --quick --out /tmp/dyno --set converter.A=0.0105
  ptctrl study run control-robustness --quick --out /tmp/robustness
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "study",
        help="list or run the studies",
        description="List or run the studies.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(metavar="ACTION", required=True)
    lister = sub.add_parser(
        "list",
        help="list the studies",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    lister.add_argument("--json", action="store_true", help="print as JSON")
    lister.set_defaults(func=_list)
    runner = sub.add_parser(
        "run",
        help="run one study",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    runner.add_argument("name", help="study name (see 'ptctrl study list')")
    runner.add_argument("--out", type=output_folder, required=True, help="output folder")
    runner.add_argument("--quick", action="store_true", help="shorter runs, same outputs")
    runner.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_parameter_options(runner)
    runner.set_defaults(func=_run)


def _list(args: argparse.Namespace) -> int:
    from ptctrl.study import all_studies

    studies = all_studies()
    if args.json:
        print(
            json.dumps(
                [{"name": s.name, "title": s.title, "reproduces": s.reproduces} for s in studies],
                indent=2,
            )
        )
        return 0
    width = max(len(s.name) for s in studies)
    for s in studies:
        print(f"{s.name:<{width}}  {s.title}  [{s.reproduces}]")
    return 0


def _run(args: argparse.Namespace) -> int:
    from ptctrl.study import get_study, run_study

    get_study(args.name)  # an unknown name fails before the parameters load
    params = parameter_overrides(args)
    output = run_study(
        args.name,
        args.out,
        quick=args.quick,
        params=params,
        progress=(lambda _m: None) if args.json else print,
    )
    if args.json:
        print(json.dumps(output.summary, indent=2, default=float))
    else:
        print(f"wrote {len(output.files)} files to {args.out}")
    return 0
