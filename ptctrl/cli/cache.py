"""``ptctrl cache``: what the compiled-code cache holds, and emptying it."""

from __future__ import annotations

import argparse
import json

__all__ = ["register"]

EPILOG = """\
examples:
  ptctrl cache info
  ptctrl cache info --json
  ptctrl cache clear

The cache ($PTCTRL_CACHE_DIR, default ~/.cache/ptctrl) keeps the C compiled from the
plants' and the MPC problems' CasADi functions, so that a second run loads instead of
compiling. It is bounded by $PTCTRL_CACHE_MAX_MB megabytes (default 2048): after each new
entry the oldest entries go. 'clear' removes every entry (the next run compiles again).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``cache`` command and its ``info`` and ``clear`` subcommands."""
    parser = subparsers.add_parser(
        "cache",
        help="show or clear the compiled-code cache",
        description="Show or clear the compiled-code cache.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)
    for name, helptext, func in (
        ("info", "folder, entries, size and size bound", _run_info),
        ("clear", "remove every compiled entry", _run_clear),
    ):
        verb = verbs.add_parser(
            name,
            help=helptext,
            description=f"Compiled-code cache: {helptext}.",
            epilog=EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        verb.add_argument("--json", action="store_true", help="print the figures as JSON")
        verb.set_defaults(func=func)


def _megabytes(n: int) -> str:
    return f"{n / 1e6:.1f} MB"


def _run_info(args: argparse.Namespace) -> int:
    from ptctrl.cache import cache_info

    info = cache_info()
    if args.json:
        print(json.dumps(info.to_dict(), indent=2))
        return 0
    d = info.to_dict()
    print(f"cache folder   {info.folder}")
    print(
        f"entries        {d['entries']} ({d['by_kind']['.casadi']} serialised functions, "
        f"{d['by_kind']['.so']} shared libraries)"
    )
    print(f"size           {_megabytes(info.size_bytes)} of {_megabytes(info.max_bytes)}")
    if info.leftovers:
        print(f"build folders  {len(info.leftovers)} (a build in progress or interrupted)")
    return 0


def _run_clear(args: argparse.Namespace) -> int:
    from ptctrl.cache import clear_cache

    info = clear_cache()
    if args.json:
        print(json.dumps({"removed": info.to_dict()}, indent=2))
        return 0
    print(
        f"removed {len(info.entries)} entries ({_megabytes(info.size_bytes)}) "
        f"and {len(info.leftovers)} build folders from {info.folder}"
    )
    return 0
