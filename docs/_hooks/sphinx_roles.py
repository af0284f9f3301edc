"""Griffe extension: reST idioms in ptctrl's docstrings rendered as Markdown.

ptctrl's docstrings are numpy style and cross-reference objects the Sphinx way
(``:class:`~ptctrl.plant.Plant```, ``:func:`simulate```, ``:data:`STUDIES```).
mkdocstrings renders docstrings as Markdown, where such roles would show up verbatim.
This extension rewrites each role into an *optional* autoref before the docstrings are
parsed: it links to the object's API entry when that object is rendered somewhere in the
guide and degrades to inline code (no warning, so ``mkdocs build --strict`` stays clean)
when it is not. Relative names (``Plant``, ``Plant.project_state``) are resolved in the
scope of the documented object.

reST *simple tables* (columns framed by ``=====  =====`` rules) become Markdown tables;
everything else is left to mkdocstrings' numpy-style parser.

Loaded through the python handler's ``extensions`` option in ``mkdocs.yml``.
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

#: ``:role:`target``` or ``:role:`~target``` or ``:role:`title <target>```.
ROLE = re.compile(
    r":(?:py:)?(?P<role>class|func|meth|mod|data|attr|exc|obj|const|ref|term)"
    r":`(?P<body>[^`]+)`"
)


#: A rule line of a reST simple table: runs of ``=`` separated by spaces.
RULE = re.compile(r"^(?P<indent> *)=+(?: +=+)+ *$")


def _columns(rule: str) -> list[tuple[int, int]]:
    return [(m.start(), m.end()) for m in re.finditer(r"=+", rule)]


def _cells(line: str, cols: list[tuple[int, int]]) -> list[str]:
    out = []
    for i, (start, _) in enumerate(cols):
        end = cols[i + 1][0] if i + 1 < len(cols) else len(line)
        out.append(line[start:end].strip())
    return out


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def simple_tables(text: str) -> str:
    """reST simple tables in ``text`` as Markdown tables (other text unchanged).

    A table is a rule, a header row, a rule, body rows and a closing rule (or, without a
    header, rule - rows - rule: the first row becomes the header). A body line whose
    first cell is empty continues the row above.
    """
    lines = text.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines):
        match = RULE.match(lines[i])
        rules = [j for j in range(i, len(lines)) if RULE.match(lines[j])][:3] if match else []
        if not match or len(rules) < 2:
            out.append(lines[i])
            i += 1
            continue
        cols = _columns(lines[i])
        indent = match["indent"]
        has_header = len(rules) == 3 and all(lines[j].strip() for j in range(i + 1, rules[1]))
        end = rules[2] if has_header else rules[1]
        rows: list[list[str]] = []
        header: list[str] | None = None
        for j in range(i + 1, end):
            if RULE.match(lines[j]):
                header, rows = (rows[0] if rows else None), []
                continue
            if not lines[j].strip():
                continue
            cells = _cells(lines[j], cols)
            if rows and not cells[0]:
                rows[-1] = [f"{a} {b}".strip() for a, b in zip(rows[-1], cells, strict=True)]
            else:
                rows.append(cells)
        if header is None and rows:
            header, rows = rows[0], rows[1:]
        if header is None:
            out.append(lines[i])
            i += 1
            continue
        if out and out[-1].strip():
            out.append("")
        out.append(indent + _row(header))
        out.append(indent + "|" + "---|" * len(cols))
        out.extend(indent + _row(r) for r in rows)
        out.append("")
        i = end + 1
    return "\n".join(out)


def _resolve(obj: griffe.Object, target: str) -> str:
    """Full path of ``target`` seen from ``obj`` (``target`` itself if unresolvable)."""
    if target.startswith("ptctrl.") or target == "ptctrl":
        return target
    head, _, rest = target.partition(".")
    scope: Any = obj
    while scope is not None:
        try:
            full = scope.resolve(head)
        except (griffe.NameResolutionError, AttributeError, KeyError):
            scope = scope.parent
            continue
        return f"{full}.{rest}" if rest else full
    return target


def _replace(obj: griffe.Object, text: str) -> str:
    def sub(match: re.Match[str]) -> str:
        body = match["body"].strip()
        explicit = re.fullmatch(r"(?P<title>.+?)\s*<(?P<target>[^>]+)>", body)
        if explicit:
            title, target = explicit["title"], explicit["target"]
        else:
            short = body.startswith("~")
            target = body.lstrip("~")
            title = target.rsplit(".", 1)[-1] if short else target
        if match["role"] in ("func", "meth") and not title.endswith(")"):
            title += "()"
        identifier = html.escape(_resolve(obj, target.strip()), quote=True)
        return (
            f'<autoref identifier="{identifier}" optional>'
            f"<code>{html.escape(title)}</code></autoref>"
        )

    return ROLE.sub(sub, text)


class SphinxRoles(griffe.Extension):
    """Rewrite the reST idioms of every docstring of a loaded package."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        stack: list[griffe.Object] = [pkg]
        seen: set[int] = set()
        while stack:
            obj = stack.pop()
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if obj.docstring is not None:
                value = obj.docstring.value
                if "==" in value:
                    value = simple_tables(value)
                if ":" in value:
                    value = _replace(obj, value)
                obj.docstring.value = value
            for member in obj.members.values():
                if not member.is_alias:
                    stack.append(member)  # type: ignore[arg-type]
