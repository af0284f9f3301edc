"""The parser class of the ``ptctrl`` commands: parts that need heavy imports come late.

``ptctrl --help`` and ``ptctrl params validate`` must not import CasADi, python-control
or the analyses, yet a few parsers need them: the choices of ``closed-loop --controller``
come from the controller registry, the epilog of ``engine equilibrium`` quotes the
equilibrium's accepted ranges. argparse formats an argument's choices when the argument
is added, so such a parser defers those parts with :meth:`CommandParser.complete_on_use`
until it parses its own arguments or formats its help, i.e. until its command is used.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

__all__ = ["CommandParser"]


class CommandParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` that can complete itself on first use.

    The parsers of subcommands are of the same class (argparse's default ``parser_class``
    is the class of the parent parser).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._completions: list[Callable[[argparse.ArgumentParser], None]] = []
        super().__init__(*args, **kwargs)

    def complete_on_use(self, complete: Callable[[argparse.ArgumentParser], None]) -> None:
        """Call ``complete(self)`` before this parser first parses or formats its help.

        Parameters
        ----------
        complete
            Adds arguments, sets the epilog, ...: whatever needs imports that the
            command line should not pay for when another command runs. Completions run
            once, in the order they were given.
        """
        self._completions.append(complete)

    def _complete(self) -> None:
        while self._completions:
            self._completions.pop(0)(self)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        self._complete()
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> NoReturn:
        """Exit 2 with one line: the command, the message and where to read more.

        argparse prints the usage block and then the message; one line naming the
        option is what a user (and a script reading stderr) needs.
        """
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")

    def format_usage(self) -> str:
        self._complete()
        return super().format_usage()

    def format_help(self) -> str:
        self._complete()
        return super().format_help()
