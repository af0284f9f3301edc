"""A small HTML page builder: headings, paragraphs, tables and embedded figures.

Pages are self-contained (figures are base64 PNG data URIs), so a report is one file
that opens anywhere, including from a CI artifact.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["ROUNDOFF", "HtmlPage", "axis_labels", "clip_roundoff", "figure_to_data_uri"]

#: Values smaller than this fraction of their quantity's scale are round-off: shown as 0.
ROUNDOFF = 1e-9

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.6rem; }
h2 { font-size: 1.25rem; margin-top: 2rem; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.6rem; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1rem 0; } figcaption { font-size: 0.85rem; color: #555; }
img { max-width: 100%; } .note { color: #555; font-size: 0.9rem; }
nav { font-size: 0.9rem; margin-bottom: -0.6rem; }
"""


def figure_to_data_uri(fig: Figure, dpi: int = 110) -> str:
    """PNG data URI of a matplotlib figure."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def axis_labels(fig: Figure) -> list[str]:
    """The non-empty x and y labels of the visible axes of ``fig``, in drawing order."""
    labels = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        labels += [text for text in (ax.get_xlabel(), ax.get_ylabel()) if text]
    return labels


def clip_roundoff(value: float, scale: float, rel: float = ROUNDOFF) -> float:
    """``value``, or 0.0 if it is below ``rel`` times ``scale`` in magnitude (round-off such
    as -1.2e-15 next to numbers of order 1, and -0.0)."""
    if math.isfinite(value) and abs(value) <= rel * abs(scale):
        return 0.0
    return value


def _fmt(value: object) -> str:
    if isinstance(value, float):
        text = f"{value:.4g}"
        return "0" if text in ("-0", "0") else text
    return html.escape(str(value))


def _clipped(rows: list[list[object]], by: Literal["columns", "rows"]) -> list[list[object]]:
    """Float cells below :data:`ROUNDOFF` of the largest float of their quantity → 0."""

    def floats(cells: Iterable[object]) -> list[float]:
        return [abs(v) for v in cells if isinstance(v, float) and math.isfinite(v)]

    if by == "rows":
        scales = [max(floats(row), default=0.0) for row in rows]
        return [
            [clip_roundoff(v, sc) if isinstance(v, float) else v for v in row]
            for row, sc in zip(rows, scales, strict=True)
        ]
    width = max((len(r) for r in rows), default=0)
    cols = [max(floats(r[j] for r in rows if j < len(r)), default=0.0) for j in range(width)]
    return [
        [clip_roundoff(v, cols[j]) if isinstance(v, float) else v for j, v in enumerate(row)]
        for row in rows
    ]


class HtmlPage:
    """Accumulates report content and writes one self-contained HTML file."""

    def __init__(self, title: str) -> None:
        self.title = title
        self._parts: list[str] = [f"<h1>{html.escape(title)}</h1>"]

    def heading(self, text: str) -> None:
        self._parts.append(f"<h2>{html.escape(text)}</h2>")

    def paragraph(self, text: str, *, note: bool = False) -> None:
        cls = ' class="note"' if note else ""
        self._parts.append(f"<p{cls}>{html.escape(text)}</p>")

    def link(self, href: str, text: str) -> None:
        self._parts.append(f'<p><a href="{html.escape(href)}">{html.escape(text)}</a></p>')

    def back_link(self, href: str, text: str = "← back to the index") -> None:
        """A navigation link to the parent page, shown under the title."""
        self._parts.insert(1, f'<nav><a href="{html.escape(href)}">{html.escape(text)}</a></nav>')

    def table(
        self,
        header: Sequence[str],
        rows: Iterable[Sequence[object]],
        *,
        quantities: Literal["columns", "rows"] = "columns",
    ) -> None:
        """A table; float cells are printed with 4 significant digits.

        ``quantities`` says whether each column (default) or each row holds one quantity
        (a KPI table with one column per controller): a float below :data:`ROUNDOFF` of
        the largest float of its quantity is round-off and printed as 0.
        """
        clipped = _clipped([list(r) for r in rows], quantities)
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "".join(
            "<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in row) + "</tr>" for row in clipped
        )
        self._parts.append(f'<table data-quantities="{quantities}"><tr>{head}</tr>{body}</table>')

    def figure(self, fig: Figure, caption: str = "") -> None:
        """Embed ``fig``; its axis labels are kept in ``data-axis-labels`` (JSON), so that
        tests can check them on the page."""
        uri = figure_to_data_uri(fig)
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        alt = html.escape(caption or "figure")
        labels = html.escape(json.dumps(axis_labels(fig), ensure_ascii=False))
        self._parts.append(
            f'<figure data-axis-labels="{labels}"><img src="{uri}" alt="{alt}">{cap}</figure>'
        )

    def render(self) -> str:
        body = "\n".join(self._parts)
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(self.title)}</title><style>{_STYLE}</style></head>"
            f"<body>\n{body}\n</body></html>\n"
        )

    def write(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.render(), encoding="utf-8")
        return path
