"""A progress bar for long commands: tqdm when installed and on a terminal, else silent."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["progress_bar"]


@contextmanager
def progress_bar(
    total: float, label: str, *, enabled: bool = True
) -> Iterator[Callable[[float], None]]:
    """Yield ``update(done)`` that advances a bar to ``done`` out of ``total``.

    Parameters
    ----------
    total
        Final value (e.g. the simulated duration [s]).
    label
        Text in front of the bar.
    enabled
        ``False`` for machine-readable output (``--json``).
    """
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is optional: no bar, same result
        tqdm = None
    if not enabled or tqdm is None or not sys.stderr.isatty():
        yield lambda _done: None
        return
    bar = tqdm(
        total=round(total, 1),
        desc=label,
        unit="s",
        leave=False,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s simulated",
    )
    try:
        yield lambda done: bar.update(max(0.0, round(done, 1) - bar.n))
    finally:
        bar.close()
