"""What a study is: a named, reproducible computation that writes figures and data."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Study", "StudyContext", "StudyOutput"]


@dataclass(frozen=True)
class StudyContext:
    """Inputs every study receives.

    Attributes
    ----------
    out
        Output folder (created by the runner).
    quick
        Shorter runs with the same outputs (for CI).
    params
        Parameter overrides by path (from ``--params FILE`` and ``--set``).
    progress
        Called with one line per finished step.
    """

    out: Path
    quick: bool = False
    params: Mapping[str, float] = field(default_factory=dict)
    progress: Callable[[str], object] = print

    def path(self, name: str) -> Path:
        """A file in the output folder."""
        return self.out / name

    def save_figure(self, fig: Any, name: str) -> Path:
        """Write a matplotlib figure as PNG and close it."""
        import matplotlib.pyplot as plt

        target = self.path(name)
        fig.savefig(target, dpi=120, bbox_inches="tight")
        plt.close(fig)
        return target

    def save_json(self, data: Any, name: str) -> Path:
        target = self.path(name)
        target.write_text(json.dumps(data, indent=2, default=float))
        return target


@dataclass(frozen=True)
class StudyOutput:
    """What a study produced: files and a JSON-able summary of its key figures."""

    files: tuple[Path, ...]
    summary: dict[str, Any]


@dataclass(frozen=True)
class Study:
    """A named study.

    Attributes
    ----------
    name
        CLI name (``tc-sensitivity``).
    title
        One line for ``ptctrl study list``.
    reproduces
        What it reproduces from the thesis (figures, tables) or which question it answers.
    run
        ``run(context) -> StudyOutput``.
    """

    name: str
    title: str
    reproduces: str
    run: Callable[[StudyContext], StudyOutput]
