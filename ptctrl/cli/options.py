"""Argument types of the ``ptctrl`` commands: a type and a range for every option.

Each factory returns a function ``str -> value`` for ``add_argument(type=...)`` that
raises :class:`argparse.ArgumentTypeError` for a malformed or out-of-range value, so a
bad option is a usage error (exit code 2) on one line naming the option, before the
command imports anything heavy. Limits that need the model (an engine's rev limiter, the
charge a cylinder holds, the length of a drive cycle) are checked by the command once it
has loaded the model, as :class:`~ptctrl.errors.ParameterError` (exit code 1).

This module imports only the standard library: every command's parser uses it on every
start of ``ptctrl``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "MAX_DT",
    "MAX_GRADE_PERCENT",
    "integer",
    "name_number",
    "name_value",
    "number",
    "output_file",
    "output_folder",
    "set_option",
]

#: Steepest road grade a command accepts [%]: the steepest public roads are ~35-40 %;
#: no car climbs a grade much above 45 % (24 deg).
MAX_GRADE_PERCENT = 45.0

#: Longest controller period [s]: a slower driver or controller cannot follow a drive
#: cycle's speed trace, sampled once per second.
MAX_DT = 1.0


def _bound_text(gt: float | None, ge: float | None, lt: float | None, le: float | None) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    return " and ".join(parts)


def number(
    unit: str = "",
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    why: str = "",
) -> Callable[[str], float]:
    """A finite float within the given bounds.

    Parameters
    ----------
    unit
        Unit shown in the message (``"s"``, ``"%"``).
    gt, ge, lt, le
        Strict and inclusive lower and upper bounds.
    why
        Reason of a physical bound, appended to the message.
    """
    suffix = f" [{unit}]" if unit else ""
    bounds = _bound_text(gt, ge, lt, le)

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number{suffix}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"'{text}' is not a finite number{suffix}")
        ok = (
            (gt is None or value > gt)
            and (ge is None or value >= ge)
            and (lt is None or value < lt)
            and (le is None or value <= le)
        )
        if not ok:
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(f"{text}{suffix} must be {bounds}{reason}")
        return value

    parse.__name__ = "number"
    return parse


def integer(
    *, ge: int | None = None, le: int | None = None, what: str = ""
) -> Callable[[str], int]:
    """An integer within ``[ge, le]``; ``what`` names its unit (``"stages"``)."""
    suffix = f" [{what}]" if what else ""
    bounds = _bound_text(None, ge, None, le)

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not an integer{suffix}") from None
        if (ge is not None and value < ge) or (le is not None and value > le):
            raise argparse.ArgumentTypeError(f"{text}{suffix} must be {bounds}")
        return value

    parse.__name__ = "integer"
    return parse


def set_option(text: str) -> tuple[str, float]:
    """``--set KEY=VALUE``: ``<component>.<parameter>`` and a finite number [SI unit]."""
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key or not raw:
        raise argparse.ArgumentTypeError(f"'{text}': expected KEY=VALUE, e.g. J1.J=0.2")
    parts = key.split(".")
    if len(parts) != 2 or not all(part.isidentifier() for part in parts):
        raise argparse.ArgumentTypeError(
            f"'{text}': '{key}' is not a parameter path '<component>.<parameter>' (e.g. J1.J)"
        )
    try:
        value = float(raw)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': value '{raw}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}': value '{raw}' is not finite")
    return key, value


def _pair(text: str, example: str) -> tuple[str, str]:
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or not raw.strip():
        raise argparse.ArgumentTypeError(f"'{text}': expected NAME=VALUE, e.g. {example}")
    return key.strip(), raw.strip()


def name_value(example: str) -> Callable[[str], tuple[str, str]]:
    """``NAME=VALUE`` with a text value (``--mode converter.stator=free``)."""

    def parse(text: str) -> tuple[str, str]:
        return _pair(text, example)

    parse.__name__ = "NAME=VALUE"
    return parse


def name_number(example: str) -> Callable[[str], tuple[str, float]]:
    """``NAME=VALUE`` with a finite number [SI unit] (``--x0 converter.w_p=150``)."""

    def parse(text: str) -> tuple[str, float]:
        key, raw = _pair(text, example)
        try:
            value = float(raw)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}': value '{raw}' is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"'{text}': value '{raw}' is not finite")
        return key, value

    parse.__name__ = "NAME=VALUE"
    return parse


def output_folder(text: str) -> Path:
    """A folder to write into: created if missing, but not an existing file."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(
            f"'{text}' is an existing file, not a folder: name a folder (it is created if "
            "missing) or move the file away"
        )
    return path


def output_file(*suffixes: str) -> Callable[[str], Path]:
    """A file to write, ending in one of ``suffixes``; not an existing folder."""

    def parse(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(
                f"'{text}': the file name must end in {' or '.join(suffixes)}"
            )
        if path.is_dir():
            raise argparse.ArgumentTypeError(
                f"'{text}' is an existing folder: name a file ending in {' or '.join(suffixes)}"
            )
        return path

    parse.__name__ = "file"
    return parse
