"""Options shared by commands: ``--params FILE`` and repeated ``--set KEY=VALUE``."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ptctrl.plant.parameters import ParameterSet

__all__ = ["add_parameter_options", "parameter_overrides"]


def add_parameter_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--params FILE`` and ``--set KEY=VALUE`` (repeatable) to ``parser``."""
    parser.add_argument("--params", metavar="FILE", help="TOML parameter file (overrides)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one parameter, e.g. --set converter.A=0.0105 (repeatable)",
    )


def parameter_overrides(args: argparse.Namespace) -> ParameterSet:
    """The parameter set given by ``--params`` and ``--set`` (empty if neither)."""
    # imported here: the plant (CasADi) loads only for a command that runs with parameters
    from ptctrl.plant.parameters import ParameterSet, load_parameters, parse_set_option

    base = load_parameters(args.params) if getattr(args, "params", None) else ParameterSet()
    sets = [parse_set_option(text) for text in getattr(args, "overrides", [])]
    return base.with_overrides(dict(sets), source="--set") if sets else base
