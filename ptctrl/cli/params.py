"""``ptctrl params``: show and validate parameter files."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from ptctrl.cli.common import (
    check_overrides_known,
    load_parameter_file,
    require_parameters,
    resolve_parameter_file,
)
from ptctrl.cli.options import set_option

if TYPE_CHECKING:
    from ptctrl.plant.parameters import ParameterSet

__all__ = ["register"]

SHOW_EPILOG = """\
example:
  ptctrl params show params.toml
  ptctrl params show params.toml --set J1.J=0.2 --json

FILE may name a packaged file (ptctrl params show honda_crv_converter). --set changes a
parameter the file has (or one its component's class declares). Values are shown in SI;
the unit is the declared one where the file names the component class, '-' where it is
not known.
"""

VALIDATE_EPILOG = """\
example:
  ptctrl params validate params.toml
  ptctrl params validate params.toml --set shaft.c=800

Checks the TOML syntax, that the file holds parameters, that every value is a finite
number or { value, unit } table and that every unit is known; for tables naming their
class (component = "Inertia") also the parameter names, the unit conversions and the
bounds. --set changes a parameter the file has (or one its component's class declares).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``params`` command and its ``show`` and ``validate`` subcommands."""
    parser = subparsers.add_parser(
        "params",
        help="show or validate a parameter file",
        description="Show or validate a TOML parameter file.",
        epilog="example:\n  ptctrl params validate params.toml\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "file",
        metavar="FILE",
        help="TOML parameter file, or the name of a packaged one (honda_crv_converter)",
    )
    common.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        type=set_option,
        metavar="KEY=VALUE",
        help="override a value of the file [SI unit], e.g. J1.J=0.2 (repeatable)",
    )

    show = verbs.add_parser(
        "show",
        parents=[common],
        help="print the values with unit and origin",
        description="Print every value of a parameter file with its unit and origin.",
        epilog=SHOW_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    show.add_argument("--json", action="store_true", help='print {"path": value, ...}')
    show.set_defaults(func=run_show)

    validate = verbs.add_parser(
        "validate",
        parents=[common],
        help="check a parameter file",
        description="Check a parameter file; exit 0 if it is valid, 1 otherwise.",
        epilog=VALIDATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    validate.set_defaults(func=run_validate)


def _load(args: argparse.Namespace, *, validate: bool = False) -> ParameterSet:
    # imported here, not at the top: every command module is imported on every start
    from ptctrl.plant.parameters import validate_parameter_file

    if validate:
        path = resolve_parameter_file(args.file)
        values = require_parameters(validate_parameter_file(path), args.file)
    else:
        values = load_parameter_file(args.file)
    if args.overrides:
        check_overrides_known(values, args.overrides, args.file)
        values = values.with_overrides(dict(args.overrides), source="--set")
    return values


def run_show(args: argparse.Namespace) -> int:
    """Print the set as a table (path, value, unit, origin) or as JSON."""
    values = _load(args)
    if args.json:
        print(json.dumps(values.to_dict(), indent=2))
        return 0
    rows = [("path", "value", "unit", "origin")]
    origin = values.origin
    rows += [
        (path, f"{value:.12g}", values.units.get(path, "-"), origin[path])
        for path, value in values.items()
    ]
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    for row in rows:
        cells = [row[0].ljust(widths[0]), row[1].rjust(widths[1]), row[2].ljust(widths[2])]
        print("  ".join([*cells, row[3]]).rstrip())
    return 0


def run_validate(args: argparse.Namespace) -> int:
    """Print ``FILE: N parameters OK``; errors propagate to ``main``."""
    values = _load(args, validate=True)
    print(f"{args.file}: {len(values)} parameters OK")
    return 0
