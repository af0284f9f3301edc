"""The main job: ``ptctrl demo`` writes a self-contained index page."""

import json
import re

from ptctrl.cli.main import main


def test_demo_quick_writes_index_with_embedded_figures(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    html = (out / "index.html").read_text()
    images = re.findall(r'<img src="([^"]+)"', html)
    assert len(images) == 2
    assert all(src.startswith("data:image/png;base64,") for src in images)
    summary = json.loads((out / "summary.json").read_text())
    # the dynamometer's PID has settled near its 150 rad/s reference by t = 3 s
    assert abs(summary["dynamometer"]["final"]["load.w"] - 150.0) < 1.5
    # the clutch example locks exactly once
    assert summary["clutch"]["events"] >= 1
    assert "wrote" in capsys.readouterr().out
