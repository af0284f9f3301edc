"""The user guide: the strict mkdocs build, the generated studies page, the code examples.

- ``test_mkdocs_build_strict`` runs ``mkdocs build --strict`` (warnings — broken links,
  docstring problems griffe reports — are errors) when mkdocs is installed
  (``pip install ".[docs]"``); skipped otherwise.
- ``test_studies_page_lists_every_study`` checks the hook that generates ``studies.md``
  from :func:`ptctrl.study.all_studies` (no mkdocs needed).
- ``test_examples_run`` executes the ``python`` code blocks of each page in order, in one
  namespace per page. A block preceded by the line ``<!-- no-run -->`` is skipped
  (long runs, files written elsewhere).
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: Upper bound on the strict build [s]; it takes ~10 s on a 2-core machine.
BUILD_TIMEOUT_S = 180

#: What a page's examples need beyond the package (skipped without it).
PAGE_NEEDS = {"how-to/export-an-fmu": ("fmpy", "a C compiler")}

FENCE = re.compile(
    r"(?P<skip><!-- no-run -->\s*\n)?^```python[^\n]*\n(?P<code>.*?)^```", re.M | re.S
)


def _load_hook():
    spec = importlib.util.spec_from_file_location(
        "docs_studies_hook", DOCS / "_hooks" / "studies.py"
    )
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _pages_with_code() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "```python" in p.read_text(encoding="utf-8"))


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings_handlers.python")
    pytest.importorskip("material")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=BUILD_TIMEOUT_S,
    )
    problems = [line for line in proc.stderr.splitlines() if "WARNING" in line or "ERROR" in line]
    assert proc.returncode == 0, "mkdocs build --strict failed:\n" + "\n".join(
        problems or proc.stderr.splitlines()[-30:]
    )
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "studies" / "index.html").is_file()


def test_studies_page_lists_every_study() -> None:
    from ptctrl.study import all_studies

    hook = _load_hook()
    page = (DOCS / "studies.md").read_text(encoding="utf-8")
    assert hook.MARKER in page, "docs/studies.md lost the marker the hook replaces"
    rendered = hook.on_page_markdown(page, page=None)
    assert hook.MARKER not in rendered
    for study in all_studies():
        assert f"## {study.name} " in rendered
        assert f"ptctrl study run {study.name} --quick" in rendered
        assert study.reproduces.replace("``", "`") in rendered


@pytest.mark.parametrize(
    "page", _pages_with_code(), ids=lambda p: str(p.relative_to(DOCS)).removesuffix(".md")
)
def test_examples_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for need in PAGE_NEEDS.get(str(page.relative_to(DOCS)).removesuffix(".md"), ()):
        if need == "a C compiler":
            if not (shutil.which("gcc") or shutil.which("cc")):
                pytest.skip("needs a C compiler")
        else:
            pytest.importorskip(need)
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    namespace: dict[str, object] = {"__name__": "__docs__"}
    text = page.read_text(encoding="utf-8")
    ran = 0
    for match in FENCE.finditer(text):
        if match["skip"]:
            continue
        line = text[: match.start("code")].count("\n") + 1
        code = compile(match["code"], f"{page.relative_to(ROOT)}:{line}", "exec")
        exec(code, namespace)
        ran += 1
    assert ran or "<!-- no-run -->" in text
