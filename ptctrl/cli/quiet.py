"""Keep CasADi's own messages off the terminal; turn its failures into one line.

CasADi writes its warnings (``CasADi - <date> WARNING("...") [file:line]``) through
Python's ``sys.stderr``, a few characters per write. A failing IPOPT or CVODES solve can
print dozens of them before ptctrl raises its own error, which is the one line the user
should read. :func:`casadi_warnings_filtered` swaps ``sys.stderr`` for a stream that
drops those lines and passes everything else (progress bars included) through at once.

A CasADi failure that ptctrl does not turn into its own error reaches the command line
as a ``RuntimeError`` whose text is CasADi's call stack; :func:`solver_failure` reduces
it to the function that failed and the reason.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

__all__ = ["CasadiFilter", "casadi_warnings_filtered", "solver_failure"]

#: How every CasADi warning line starts.
PREFIX = "CasADi - "


class CasadiFilter:
    """A text stream that forwards to ``target`` all lines but CasADi's warnings.

    Parameters
    ----------
    target
        The real stream (``sys.stderr``).

    Attributes
    ----------
    dropped
        The dropped lines, last ones kept (at most 100), for a debugging session.
    """

    def __init__(self, target: TextIO) -> None:
        self.target = target
        self.dropped: list[str] = []
        self._pending = ""  # start of a line that may still turn out to be CasADi's
        self._passing = False  # the current line is someone else's: forward as it comes

    def write(self, text: str) -> int:
        """Forward ``text`` except CasADi's warning lines; returns ``len(text)``."""
        rest = text
        while rest:
            nl = rest.find("\n")
            chunk, rest = (rest, "") if nl < 0 else (rest[: nl + 1], rest[nl + 1 :])
            ends = chunk.endswith("\n")
            if self._passing:
                self.target.write(chunk)
            else:
                self._pending += chunk
                line = self._pending
                if line.startswith(PREFIX):
                    if ends:
                        self.dropped = [*self.dropped[-99:], line.rstrip("\n")]
                        self._pending = ""
                elif not ends and PREFIX.startswith(line):
                    pass  # too short to tell yet
                else:
                    self.target.write(line)
                    self._pending = ""
                    self._passing = not ends
            if ends:
                self._passing = False
        return len(text)

    def flush(self) -> None:
        """Flush the target (a held partial CasADi line stays held)."""
        self.target.flush()

    def isatty(self) -> bool:
        """Whether the target is a terminal (progress bars ask)."""
        return bool(getattr(self.target, "isatty", lambda: False)())

    def __getattr__(self, name: str) -> object:  # encoding, fileno, ...
        return getattr(self.target, name)


@contextmanager
def casadi_warnings_filtered() -> Iterator[CasadiFilter]:
    """Run the body with ``sys.stderr`` filtered by a :class:`CasadiFilter`."""
    original = sys.stderr
    stream = CasadiFilter(original)
    sys.stderr = stream
    try:
        yield stream
    finally:
        if stream._pending and not stream._pending.startswith(PREFIX):
            original.write(stream._pending)
        sys.stderr = original


_CALL = re.compile(r"Error in Function::(?:call|operator\(\)) for '([^']+)' \[(\w+)\]")


def solver_failure(exc: BaseException) -> str | None:
    """One line for a CasADi ``RuntimeError`` (the function that failed, the reason).

    Returns
    -------
    str or None
        ``None`` if ``exc`` does not come from CasADi.
    """
    text = str(exc)
    if not isinstance(exc, RuntimeError) or ("casadi" not in text and ".../" not in text):
        return None
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    call = _CALL.search(text)
    where = f"function '{call.group(1)}' ({call.group(2)})" if call else "a numerical function"
    # the last line of CasADi's stack is the innermost reason; drop its source location
    reason = re.sub(r"\s*\[?\.\.\./casadi/\S+\]?", "", lines[-1]) if lines else ""
    reason = re.sub(r"^.*?(?:Error in|failed)[^:]*:\s*", "", reason).strip(" :.")
    return f"solver failure in {where}" + (f": {reason}" if reason else "")
