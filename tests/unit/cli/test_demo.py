"""The main job: ``ptctrl demo`` writes the damping report, a closed loop and an index."""

import json
import re

import pytest

from ptctrl.cli.main import main

pytestmark = pytest.mark.integration


def _images(html: str) -> list[str]:
    return re.findall(r'<img src="([^"]+)"', html)


def test_demo_quick_writes_linked_reports_with_embedded_figures(tmp_path, capsys):
    out = tmp_path / "ptctrl-out"
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    index = (out / "index.html").read_text()
    links = re.findall(r'<a href="([^"]+)"', index)
    assert {"damping/index.html", "closed_loop/index.html", "rigs/index.html"} <= set(links)
    for link in [link for link in links if link.endswith(".html")]:  # not summary.json
        page = (out / link).read_text()
        images = _images(page)
        assert images, link
        assert all(src.startswith("data:image/png;base64,") for src in images)
    damping = json.loads((out / "damping" / "damping.json").read_text())
    assert set(damping["modes"]) == {"multiplication", "coupling", "reverse"}
    summary = json.loads((out / "summary.json").read_text())
    baseline = summary["closed_loop"]["baseline"]
    assert baseline["within_2kmh_fraction"] >= 0.98
    assert abs(baseline["energy_balance_residual"]) < 5e-3
    assert "wrote" in capsys.readouterr().out
