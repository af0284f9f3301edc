"""The generated pages, as a reader meets them (issue 18, "Pages").

One generation per module, at quick settings: ``ptctrl demo --quick`` (index, damping,
closed loop, rigs), ``ptctrl report damping --quick --json`` and ``ptctrl report
driveline``. The checks read the HTML: units on every axis label (the labels are kept on
each ``<figure>`` by :class:`~ptctrl.reports.html.HtmlPage`), no table cell showing
round-off, the CLI's sweep summary equal to the table's maximum, every output file linked
from its page, and the pages load in headless Chromium without console messages.
"""

from __future__ import annotations

import contextlib
import functools
import html
import io
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ptctrl.cli.main import main

# one generation of every page takes about a minute: in the slow selection (CI runs it)
pytestmark = [pytest.mark.integration, pytest.mark.slow]

_NUMBER = re.compile(r"[-+−]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?", re.IGNORECASE)
_UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Generate every page once: ``{"out": demo folder, "damping": CLI damping folder,
    "damping_summary": its --json output, "driveline": driveline folder}``."""
    import ptctrl.analysis.converter_damping as cd
    from ptctrl.demo import run_demo

    root = tmp_path_factory.mktemp("pages")
    analyse = cd.converter_damping

    @functools.cache
    def quick_default(quick: bool):  # type: ignore[no-untyped-def]
        return analyse(quick=quick)

    def once(params=None, *, J0=None, quick=False, **rest):  # type: ignore[no-untyped-def]
        if params is None and J0 is None and not rest:
            return quick_default(quick)
        return analyse(params, J0=J0, quick=quick, **rest)

    with pytest.MonkeyPatch.context() as mp:
        # the demo and 'report damping --quick' analyse the same default converter: once
        mp.setattr(cd, "converter_damping", once)
        run_demo(root / "demo", quick=True, progress=None)
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(["report", "damping", "--quick", "--json", "--out", str(root / "d")]) == 0
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["report", "driveline", "--out", str(root / "dl")]) == 0
    return {
        "out": root / "demo",
        "damping": root / "d",
        "damping_summary": json.loads(buf.getvalue()),
        "driveline": root / "dl",
    }


def _index_pages(p: dict[str, object]) -> list[Path]:
    folders = [p["out"], p["damping"], p["driveline"]]
    return sorted(f for d in folders for f in Path(d).rglob("index.html"))  # type: ignore[arg-type]


def _html(path: Path) -> str:
    # drop the embedded PNGs: the checks read the markup
    return re.sub(r'src="data:image/png;base64,[^"]*"', 'src=""', path.read_text())


def _tables(text: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """``(quantities, header, rows)`` of every table, cell texts unescaped."""
    out = []
    for attrs, body in re.findall(r"<table([^>]*)>(.*?)</table>", text, re.S):
        quantities = re.search(r'data-quantities="(\w+)"', attrs)
        rows = [
            [
                html.unescape(re.sub(r"<[^>]+>", "", c))
                for c in re.findall(r"<t[dh]>(.*?)</t[dh]>", r)
            ]
            for r in re.findall(r"<tr>(.*?)</tr>", body, re.S)
        ]
        out.append((quantities.group(1) if quantities else "columns", rows[0], rows[1:]))
    return out


def _numbers(cell: str) -> list[tuple[str, float]]:
    return [(m, float(m.replace("−", "-"))) for m in _NUMBER.findall(cell)]


def test_every_axis_label_has_a_unit(pages):
    seen = 0
    for page in _index_pages(pages):
        for raw in re.findall(r'<figure data-axis-labels="([^"]*)"', page.read_text()):
            labels = json.loads(html.unescape(raw))
            assert labels, f"{page}: a figure without axis labels"
            for label in labels:
                seen += 1
                assert _UNIT.search(label), f"{page}: axis label {label!r} has no [unit]"
    assert seen > 30


def test_no_table_cell_shows_round_off(pages):
    """No number below 1e-9 of its quantity's scale (a column, a KPI table's row, or the
    columns of a table that share one unit), and no negative zero."""
    checked = 0
    for page in _index_pages(pages):
        for quantities, header, rows in _tables(_html(page)):
            if quantities == "rows":
                groups = {i: [(i, None)] for i in range(len(rows))}
                cells = {(i, None): [c for c in row[1:]] for i, row in enumerate(rows)}
            else:
                units = [(_UNIT.search(h) or [f"#{j}"])[0] for j, h in enumerate(header)]
                groups = {}
                for j, u in enumerate(units):
                    groups.setdefault(u, []).append((None, j))
                cells = {(None, j): [r[j] for r in rows if j < len(r)] for j in range(len(header))}
            for members in groups.values():
                values = [n for m in members for c in cells[m] for n in _numbers(c)]
                scale = max((abs(v) for _, v in values), default=0.0)
                for text, v in values:
                    checked += 1
                    where = f"{page}: {header} -> {text!r}"
                    assert not (v == 0.0 and text.lstrip("+").startswith(("-", "−"))), where
                    assert v == 0.0 or abs(v) >= 1e-9 * scale, where
    assert checked > 300


def test_cli_sweep_summary_is_the_tables_maximum(pages):
    page = _html(Path(pages["damping"]) / "index.html")  # type: ignore[arg-type]
    (table,) = [t for t in _tables(page) if "difference [dB]" in t[1]]
    _, header, rows = table
    diff, verdict = header.index("difference [dB]"), header.index("within 1 dB")
    checked = [abs(float(r[diff])) for r in rows if r[verdict] != "below floor"]
    summary = pages["damping_summary"]["max_sweep_difference_db"]  # type: ignore[index]
    assert len(checked) > len(rows) // 2
    assert summary == pytest.approx(max(checked), abs=5e-4)  # the table prints 3 decimals


def test_every_output_file_is_linked_and_every_link_resolves(pages):
    for page in _index_pages(pages):
        text = page.read_text()
        hrefs = set(re.findall(r'<a href="([^"]+)"', text))
        for href in hrefs:
            assert (page.parent / href).resolve().exists(), f"{page}: broken link {href}"
        for f in page.parent.iterdir():
            want = f"{f.name}/index.html" if f.is_dir() else f.name
            if f.name != "index.html" and (f.is_file() or (f / "index.html").exists()):
                assert want in hrefs, f"{page}: {want} is not linked"


def test_demo_subpages_link_back_and_index_explains_itself(pages):
    out = Path(pages["out"])  # type: ignore[arg-type]
    for sub in ("damping", "closed_loop", "rigs"):
        assert 'href="../index.html"' in (out / sub / "index.html").read_text(), sub
    index = html.unescape(_html(out / "index.html"))
    assert "real-time x" not in index
    assert "Real-time factor: simulated time divided by the wall-clock time" in index
    assert "CPU time [s]" in index
    assert "Acausal Powertrain Modelling with Application to Model-based Powertrain" in index


def test_closed_loop_page_flags_chatter_and_kpis_json_has_what_it_shows(pages):
    folder = Path(pages["out"]) / "closed_loop"  # type: ignore[operator]
    page = html.unescape(_html(folder / "index.html"))
    kpis = json.loads((folder / "kpis.json").read_text())
    for name, row in kpis.items():
        for key in ("step_ms_p50", "step_ms_p95", "step_ms_p99", "throttle_tv_per_s"):
            assert np.isfinite(row[key]), (name, key)
        assert f"{name}: throttle total variation {row['throttle_tv_per_s']:.3f} /s" in page
        if row["throttle_spikes"]:
            first = row["throttle_spike_times_s"][0]
            assert f"{first:.1f}" in page
    assert "throttle total variation [1/s]" in page
    assert "step time p95 [ms]" in page
    assert "logarithmic axes" in page


def test_rig_starts_consistently_and_has_no_empty_event_table(pages):
    rigs = Path(pages["out"]) / "rigs"  # type: ignore[operator]
    dyno = pd.read_csv(rigs / "dynamometer.csv", index_col=0)
    # the load is 20 N·m: no start-up spike of the motor or shaft torque, no speed jump
    assert dyno["dyno.tau_em"].abs().max() < 30.0
    assert dyno["shaft.tau"].abs().max() < 30.0
    assert dyno["load.w"].iloc[0] == pytest.approx(150.0)
    assert dyno["load.w"].min() > 145.0
    for _, header, rows in _tables(_html(rigs / "index.html")):
        assert rows, f"empty table {header}"


def test_damping_and_driveline_tables_print_their_units_and_no_negative_zero(pages):
    damping = html.unescape(_html(Path(pages["damping"]) / "index.html"))  # type: ignore[arg-type]
    assert "<th>step [N·m]</th>" in damping
    assert "e-15" not in damping
    assert "e-14" not in damping
    driveline = html.unescape(_html(Path(pages["driveline"]) / "index.html"))  # type: ignore[arg-type]
    assert "-0.0000" not in driveline
    caption = re.search(r"<figcaption>Gain \|a/τ_e\|.*?</figcaption>", driveline, re.S)
    assert caption
    assert "notch near 1 Hz" in caption.group(0)


def _chromium() -> str | None:
    return next(
        (c for c in ("chromium", "chromium-browser", "google-chrome") if shutil.which(c)), None
    )


@pytest.mark.skipif(_chromium() is None, reason="no chromium on this machine")
def test_pages_load_in_headless_chromium(pages, tmp_path):
    for k, page in enumerate(_index_pages(pages)):
        shot = tmp_path / f"page{k}.png"
        run = subprocess.run(
            [
                _chromium(),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--enable-logging=stderr",
                "--v=0",
                "--window-size=1100,2000",
                f"--screenshot={shot}",
                page.as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert run.returncode == 0, run.stderr[-2000:]
        # the pages carry no script: any console line is an error (a bad image, markup)
        console = [line for line in run.stderr.splitlines() if ":CONSOLE" in line]
        assert not console, f"{page}: {console}"
        assert shot.stat().st_size > 20_000, page  # a rendered page, not a blank one
