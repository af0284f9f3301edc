"""``ptctrl report closed-loop`` writes a self-contained comparison report."""

import json
import re

import pytest

from ptctrl.cli.main import main

pytestmark = pytest.mark.integration


def test_closed_loop_report_compares_controllers(tmp_path):
    out = tmp_path / "cl"
    code = main(
        [
            "report",
            "closed-loop",
            "--duration",
            "20",
            "--controllers",
            "baseline",
            "throttle-mpc",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    html = (out / "index.html").read_text()
    images = re.findall(r'<img src="([^"]+)"', html)
    assert len(images) == 2
    assert all(src.startswith("data:image/png;base64,") for src in images)
    kpis = json.loads((out / "kpis.json").read_text())
    assert set(kpis) == {"baseline", "throttle-mpc"}
    for row in kpis.values():
        assert row["speed_rms_error_kmh"] < 2.0
        assert row["step_ms_p99"] > 0.0
