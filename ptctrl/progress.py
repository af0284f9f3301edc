"""Progress of long runs on stderr, and a Ctrl-C that stops them.

A base module (the standard library and :mod:`ptctrl.errors` only), usable from every
layer.

Progress
    :class:`Progress` reports ``done`` of ``total`` on ``sys.stderr``: a redrawn bar on a
    terminal (at most every :data:`TTY_INTERVAL_S`), sparse plain lines otherwise (at
    most every :data:`LINE_INTERVAL_S`, so a run of a few seconds prints nothing; the
    ``PTCTRL_PROGRESS_INTERVAL`` environment variable overrides it). A bar started while
    another is shown stays silent (a sweep's cases, a study's simulations), :func:`note`
    prints a one-off line such as ``compiling function 3: sim`` between redraws, and
    :func:`set_quiet` (``--json``, ``--quiet``) silences everything. Progress never goes
    to stdout.

Interrupts
    CasADi checks for Ctrl-C inside its solvers and integrators and turns it into a
    failed solve: IPOPT stops with ``User_Requested_Stop`` and the caller carries on,
    CVODES reports a failed right-hand side, and during a compile the C compiler dies and
    CasADi reports "Compilation failed". :func:`interruptible` installs a SIGINT handler
    that remembers the Ctrl-C (and raises :class:`KeyboardInterrupt` as Python's own
    does); :func:`check_interrupt`, called after solves and once per simulation sample
    (every :meth:`Progress.update` calls it too), raises :class:`KeyboardInterrupt` once
    one was seen, and leaving :func:`interruptible` turns any exception raised after a
    Ctrl-C into :class:`KeyboardInterrupt`.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import TextIO

__all__ = [
    "LINE_INTERVAL_S",
    "TTY_INTERVAL_S",
    "Progress",
    "check_interrupt",
    "interrupt_seen",
    "interruptible",
    "is_quiet",
    "note",
    "set_quiet",
]

#: Least time between two redraws of a bar on a terminal [s].
TTY_INTERVAL_S = 0.2
#: Least time between two plain progress lines (stderr not a terminal) [s].
LINE_INTERVAL_S = 10.0
#: Width of the bar [characters].
BAR_WIDTH = 24


class _State:
    """Module state: quiet, the bars shown, a Ctrl-C seen."""

    def __init__(self) -> None:
        self.quiet = False
        # weak: a bar whose run raised before close() goes with its frame
        self.shown: weakref.WeakSet[Progress] = weakref.WeakSet()
        self.interrupted = False
        self.lock = threading.Lock()


_STATE = _State()


# -- quiet -------------------------------------------------------------------------------
def set_quiet(quiet: bool) -> bool:
    """Silence (``True``) or allow progress output; returns the previous setting."""
    previous, _STATE.quiet = _STATE.quiet, bool(quiet)
    return previous


def is_quiet() -> bool:
    """Whether progress output is silenced (:func:`set_quiet`)."""
    return _STATE.quiet


def _line_interval() -> float:
    value = os.environ.get("PTCTRL_PROGRESS_INTERVAL")
    if value:
        try:
            return max(0.0, float(value))
        except ValueError:
            pass  # a malformed setting: the default, progress is no reason to fail
    return LINE_INTERVAL_S


def _stream_is_tty(stream: TextIO) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if isatty is not None else False
    except (OSError, ValueError):  # closed stream
        return False


# -- progress ----------------------------------------------------------------------------
class Progress:
    """Progress of one long run: ``done`` of ``total`` ``unit``, reported on stderr.

    Parameters
    ----------
    total
        Final value of ``done`` (a duration [s], a number of cases, ...).
    label
        What runs (``"simulating"``, ``"sweep"``).
    unit
        Unit of ``done`` and ``total`` in the text (``"s"``, ``"cases"``).
    stream
        Where to write (default ``sys.stderr`` at each write, so a filtered stderr is
        honoured); never stdout.
    tty
        Terminal (bar) or plain lines; default: ask the stream.
    interval
        Least time between two outputs [s]; default :data:`TTY_INTERVAL_S` on a
        terminal, :data:`LINE_INTERVAL_S` (or ``PTCTRL_PROGRESS_INTERVAL``) otherwise.
    clock
        Time source [s] (tests pass their own).

    Notes
    -----
    Use it as a context manager, or call :meth:`close` at the end. Plain lines read
    ``simulating: 40% (548 of 1370 s)``; when any was printed, :meth:`close` prints a
    last ``simulating: done (1370 s in 12.3 s)``. On a terminal the bar is redrawn in
    place and erased by :meth:`close`.
    """

    def __init__(
        self,
        total: float,
        label: str,
        *,
        unit: str = "",
        stream: TextIO | None = None,
        tty: bool | None = None,
        interval: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = float(total)
        self.label = label
        self.unit = unit
        self._stream = stream
        self._clock = clock
        self._t0 = clock()
        self._last: float | None = None  # time of the last output
        self._drawn = False  # a bar is on the terminal's current line
        self._printed = 0  # plain lines printed
        self.done = 0.0
        self.closed = False
        with _STATE.lock:
            # a bar inside another's run (a study's simulations) stays silent
            self.silent = _STATE.quiet or bool(_STATE.shown)
            if not self.silent:
                _STATE.shown.add(self)
        self.tty = _stream_is_tty(self.stream) if tty is None else tty
        if interval is None:
            interval = TTY_INTERVAL_S if self.tty else _line_interval()
        self.interval = float(interval)

    @property
    def stream(self) -> TextIO:
        """The stream written to."""
        return self._stream if self._stream is not None else sys.stderr

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __call__(self, done: float) -> None:
        """Same as :meth:`update` (a ``progress`` callback)."""
        self.update(done)

    def update(self, done: float) -> None:
        """Set the progress to ``done``; writes only when the interval has passed.

        Raises
        ------
        KeyboardInterrupt
            If Ctrl-C was pressed (:func:`check_interrupt`).
        """
        check_interrupt()
        self.done = float(done)
        if self.silent or self.closed or _STATE.quiet:
            return
        now = self._clock()
        # the first output waits one interval too: a short run prints nothing
        since = now - (self._last if self._last is not None else self._t0)
        if since < self.interval:
            return
        self._last = now
        if self.tty:
            self._draw()
        else:
            self._write(f"{self.label}: {self._fraction_text()}\n")
            self._printed += 1

    def close(self) -> None:
        """End the report: erase the bar, or a last plain line if any was printed."""
        if self.closed:
            return
        self.closed = True
        with _STATE.lock:
            _STATE.shown.discard(self)
        if self.silent:
            return
        if self._drawn:
            self._erase()
        elif self._printed and not _STATE.quiet:
            total = f"{_number(self.total)} {self.unit}".strip()
            self._write(f"{self.label}: done ({total} in {self._clock() - self._t0:.1f} s)\n")

    # -- text ----------------------------------------------------------------------------
    def _percent(self) -> float:
        if self.total <= 0:
            return 100.0
        return min(100.0, max(0.0, 100.0 * self.done / self.total))

    def _fraction_text(self) -> str:
        of = f"{_number(self.done)} of {_number(self.total)} {self.unit}".strip()
        return f"{self._percent():.0f}% ({of})"

    def bar_text(self) -> str:
        """The bar as drawn on a terminal (without the carriage return)."""
        filled = round(BAR_WIDTH * self._percent() / 100.0)
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        return f"{self.label}: [{bar}] {self._fraction_text()}"

    def _draw(self) -> None:
        self._write("\r" + self.bar_text() + "\x1b[K")
        self._drawn = True

    def _erase(self) -> None:
        self._write("\r\x1b[K")
        self._drawn = False

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # stderr closed or gone: progress is optional
            self.silent = True


def _number(value: float) -> str:
    return f"{value:.0f}" if abs(value) >= 10 or value == int(value) else f"{value:.1f}"


def note(message: str) -> None:
    """Print ``message`` as one line on stderr (not when quiet), above a bar if one is shown.

    For one-off events of a long run, e.g. ``compiling function 3: sim``.
    """
    if _STATE.quiet:
        return
    drawn = [p for p in _STATE.shown if p._drawn]
    for p in drawn:
        p._erase()
    try:
        sys.stderr.write(message + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        return
    for p in drawn:
        p._draw()


# -- interrupts --------------------------------------------------------------------------
def interrupt_seen() -> bool:
    """Whether Ctrl-C was pressed inside :func:`interruptible` (and not yet handled)."""
    return _STATE.interrupted


def check_interrupt() -> None:
    """Raise :class:`KeyboardInterrupt` if Ctrl-C was pressed (a solver may have eaten it).

    Call it after CasADi calls that catch the interrupt themselves (IPOPT, CVODES) and
    in long loops.
    """
    if _STATE.interrupted:
        raise KeyboardInterrupt


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _STATE.interrupted = True
    raise KeyboardInterrupt


@contextmanager
def interruptible() -> Iterator[None]:
    """Run the body so that Ctrl-C stops it with :class:`KeyboardInterrupt`.

    Installs a SIGINT handler (in the main thread only) that remembers the interrupt
    before raising; an exception leaving the body after a Ctrl-C (a solver failure it
    caused) becomes :class:`KeyboardInterrupt`, and so does a normal end (the interrupt
    was eaten by a solver after the last check). On exit the previous handler is back,
    the flag cleared and any bar erased.
    """
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, _on_sigint) if main else None
    _STATE.interrupted = False
    try:
        try:
            yield
        except KeyboardInterrupt:
            raise
        except BaseException:
            if _STATE.interrupted:
                raise KeyboardInterrupt from None
            raise
        if _STATE.interrupted:
            raise KeyboardInterrupt
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
        _STATE.interrupted = False
        for p in list(_STATE.shown):
            if p._drawn:
                p._erase()
        _STATE.shown.clear()
