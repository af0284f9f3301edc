"""mkdocs hook: the catalogue of studies on ``studies.md``, generated at build time.

``studies.md`` carries the marker :data:`MARKER`; this hook replaces it with one section
per study of :func:`ptctrl.study.all_studies` — its name, title, what it reproduces from
the thesis, the command that runs it and its module docstring — so the page can never
fall behind the catalogue. ``tests/test_docs.py`` checks the rendering without mkdocs.
"""

from __future__ import annotations

import importlib
import re
import textwrap
from typing import Any

#: Placeholder in ``docs/studies.md`` replaced by :func:`studies_markdown`.
MARKER = "<!-- studies: generated from ptctrl.study.all_studies() -->"

_ROLE = re.compile(r":(?:py:)?[a-z]+:`~?([^`]+)`")


def _inline(text: str) -> str:
    """reST inline markup as Markdown: ``x`` -> `x`, :role:`~a.b` -> `b`."""
    text = _ROLE.sub(lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", text)
    return re.sub(r"``(.+?)``", r"`\1`", text)


def _docstring_markdown(doc: str) -> str:
    """A study module's docstring (first line dropped) as Markdown.

    Paragraphs stay paragraphs; a reST definition list (a term line followed by indented
    lines) becomes a bullet list ``- term: definition``.
    """
    lines = textwrap.dedent("\n".join(doc.strip().splitlines()[1:])).strip("\n").splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if line.strip() and not line.startswith(" ") and nxt.startswith("    "):
            body = []
            i += 1
            while i < len(lines) and lines[i].startswith("    "):
                body.append(lines[i].strip())
                i += 1
            out.append(f"- {_inline(line.strip())}: {_inline(' '.join(body))}")
            continue
        if out and out[-1].startswith("- ") and not line.strip() and nxt.startswith("``"):
            i += 1  # keep a definition list together
            continue
        out.append(_inline(line))
        i += 1
    return "\n".join(out).strip()


def studies_markdown() -> str:
    """One section per registered study, in catalogue order."""
    from ptctrl.study import all_studies

    parts = [
        "| study | what it computes | reproduces |",
        "|---|---|---|",
    ]
    studies = all_studies()
    for s in studies:
        parts.append(f"| [`{s.name}`](#{s.name}) | {_inline(s.title)} | {_inline(s.reproduces)} |")
    parts.append("")
    for s in studies:
        module = importlib.import_module(s.run.__module__)
        parts += [
            f"## {s.name} {{ #{s.name} }}",
            "",
            f"**{_inline(s.title)}** — reproduces {_inline(s.reproduces)}.",
            "",
            "```bash",
            f"ptctrl study run {s.name} --out out/{s.name}            # full run",
            f"ptctrl study run {s.name} --quick --out out/{s.name}    # short run (CI)",
            "```",
            "",
        ]
        body = _docstring_markdown(module.__doc__ or "")
        if body:
            parts += [body, ""]
        parts += [f"Source: `{module.__name__}`.", ""]
    return "\n".join(parts)


def on_page_markdown(markdown: str, page: Any, **kwargs: Any) -> str:
    """mkdocs event: fill in the catalogue on the studies page."""
    if MARKER in markdown:
        return markdown.replace(MARKER, studies_markdown())
    return markdown
