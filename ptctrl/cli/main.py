"""Entry point of the ``ptctrl`` command: the top-level parser and error handling.

To add a command, write a module ``ptctrl/cli/<command>.py`` with a function
``register(subparsers)`` that calls ``subparsers.add_parser(...)`` and sets
``func=<function (args) -> int>`` with ``set_defaults``, then add the module to
:data:`COMMANDS`.

Every command module is imported (and registered) on every start, so it imports only
the standard library and light ``ptctrl.cli`` modules at its top; a command imports its
machinery (CasADi, the plant, the analyses, ...) in the function that runs it, and a
parser whose arguments need such imports defers them with
:meth:`~ptctrl.cli.parser.CommandParser.complete_on_use`. ``ptctrl --help``,
``--version`` and ``params validate`` thus start without the stack
(``tests/unit/cli/test_startup.py``).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import ptctrl
from ptctrl.cli import (
    cache,
    closed_loop,
    demo,
    engine,
    export,
    params,
    report,
    simulate,
    study,
    sweep,
    tc,
)
from ptctrl.cli.parser import CommandParser
from ptctrl.cli.quiet import casadi_warnings_filtered, solver_failure
from ptctrl.errors import PtctrlError
from ptctrl.progress import interruptible, set_quiet

__all__ = ["COMMANDS", "build_parser", "main"]

#: Command modules, each exposing ``register(subparsers)``.
COMMANDS = (demo, params, simulate, study, tc, report, sweep, export, engine, closed_loop, cache)

EPILOG = """\
exit codes:
  0  success
  1  error in the model, the data or a solver (one line 'ptctrl: error: ...' on stderr)
  2  usage error: a malformed or out-of-range option (one line naming the option)
  3  internal error (a bug: set PTCTRL_DEBUG=1 for the traceback)

examples:
  ptctrl params show honda_crv_converter
  ptctrl study list

run 'ptctrl <command> --help' for a command's options and an example.
"""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every command of :data:`COMMANDS` registered."""
    parser = CommandParser(
        prog="ptctrl",
        description="Symbolic acausal powertrain plants, linearization and MPC.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"ptctrl {ptctrl.__version__}")
    subparsers = parser.add_subparsers(title="commands", metavar="COMMAND", required=True)
    for module in COMMANDS:
        module.register(subparsers)
    return parser


def _one_line(message: str) -> str:
    return "; ".join(line.strip() for line in message.splitlines() if line.strip())


def _cancel_background_compiles() -> None:
    """Background compiles end with an interrupted command (not at exit, after it)."""
    # a command that never loaded the cache started none (and Ctrl-C imports no CasADi)
    cache = sys.modules.get("ptctrl.cache")
    if cache is not None:
        cache.cancel_background()


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ptctrl`` with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Returns
    -------
    int
        0 on success, 1 for a :class:`~ptctrl.errors.PtctrlError`, an unreadable
        file or a solver failure (reported as one line on stderr, never a traceback), 2
        for a usage error (one line naming the option), 3 for a bug, 130 on Ctrl-C.
        CasADi's own warnings are kept off stderr (``PTCTRL_DEBUG=1`` shows them).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) and usage errors (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    debug = bool(os.environ.get("PTCTRL_DEBUG"))
    # progress on stderr, but none with machine-readable output
    set_quiet(bool(getattr(args, "json", False) or getattr(args, "quiet", False)))
    try:
        if debug:  # CasADi's warnings too
            with interruptible():
                return int(args.func(args))
        # Ctrl-C that a solver caught (and the failure it caused) -> KeyboardInterrupt
        with casadi_warnings_filtered(), interruptible():
            return int(args.func(args))
    except PtctrlError as exc:
        message = str(exc)
    except BrokenPipeError:  # output piped into e.g. head, which stopped reading
        return 0
    except OSError as exc:  # FileNotFoundError, PermissionError, IsADirectoryError, ...
        where = f"{exc.filename}: " if exc.filename else ""
        message = f"{where}{exc.strerror or exc}"
    except KeyboardInterrupt:
        _cancel_background_compiles()
        print("ptctrl: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug in ptctrl, not in the user's input: say so, briefly
        if debug:
            raise
        failure = solver_failure(exc)
        if failure is not None:  # a CasADi function or solver failed on this input
            print(f"ptctrl: error: {_one_line(failure)}", file=sys.stderr)
            return 1
        print(
            f"ptctrl: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
            "(set PTCTRL_DEBUG=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return 3
    print(f"ptctrl: error: {_one_line(message)}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
