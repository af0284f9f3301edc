"""The closed-loop report's drivability section and its robustness section."""

import json
import re

import pytest

from ptctrl.controllers.drivability import (
    VIOLATION_KINDS,
    DrivabilityConstraints,
    DrivabilityReport,
    check_drivability,
)
from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.reports.closed_loop_report import (
    drivability_rows,
    write_closed_loop_report,
    write_robustness_report,
)
from ptctrl.study.control_robustness import RobustnessCase, RobustnessResult, run_robustness

pytestmark = pytest.mark.integration


def _text(html: str) -> str:
    return re.sub(r"<img[^>]*>", "", html)


def test_drivability_rows_are_the_counts_by_kind_and_their_total():
    a = DrivabilityReport(counts={k: 0 for k in VIOLATION_KINDS} | {"dwell": 2, "reversal": 1})
    b = DrivabilityReport(counts={k: 0 for k in VIOLATION_KINDS})
    rows = drivability_rows({"a": a, "b": b})
    assert [r[0] for r in rows] == [*VIOLATION_KINDS, "total"]
    by = {r[0]: r[1:] for r in rows}
    assert by["dwell"] == [2, 0]
    assert by["reversal"] == [1, 0]
    assert by["total"] == [3, 0]


@pytest.fixture(scope="module")
def run():
    """The thesis baseline's launch: 1→2→3 within 20 s of UDDS (15-35 s)."""
    return run_closed_loop("thesis", load_cycle("udds").segment(15.0, 20.0))


def test_report_counts_violations_of_the_constraint_set_it_is_given(run, tmp_path):
    """Against the shipped set the launch is clean; with a 100 s dwell each shift after
    the first violates it, and the page and kpis.json say so, with the times."""
    strict = DrivabilityConstraints.from_parameters({"drivability.min_dwell": 100.0})
    expected = check_drivability(run.run, strict)
    assert run.kpis.shifts >= 2
    assert expected.counts["dwell"] == run.kpis.shifts - 1
    for name, constraints, dwell in (
        ("shipped", None, 0),
        ("strict", strict, expected.counts["dwell"]),
    ):
        out = tmp_path / name
        write_closed_loop_report({"thesis": run}, out, constraints=constraints)
        kpis = json.loads((out / "kpis.json").read_text())
        assert kpis["thesis"]["drivability"]["counts"]["dwell"] == dwell
        html = _text((out / "index.html").read_text())
        assert "<h2>Drivability</h2>" in html
        assert "<td>step CPU time p99 [ms]</td>" in html
        assert "<td>throttle·brake overlap (share of samples) [1]</td>" in html
        assert f"<tr><td>dwell</td><td>{dwell}</td></tr>" in html
        if dwell:
            first = expected.times["dwell"][0]
            assert f"thesis: dwell at {first:.1f}" in html
        else:
            assert "thesis: no violation." in html


def test_robustness_section_in_the_report_and_on_its_own(run, tmp_path):
    case = RobustnessCase("udds[15+5s]", "standard", "udds", 15.0, 5.0)
    result = run_robustness([case], ("thesis", "production"))
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "robustness.json").write_text(json.dumps(result.to_json()))
    loaded = RobustnessResult.load(tmp_path / "study")
    page = write_closed_loop_report({"thesis": run}, tmp_path / "cl", robustness=loaded)
    alone = write_robustness_report(loaded, tmp_path / "alone")
    for path, figures in ((page, 2 + 3), (alone, 3)):
        html = (path).read_text()
        assert len(re.findall(r'<img src="data:image/png;base64,', html)) == figures
        text = _text(html)
        assert "Robustness suite (control-robustness study)" in text
        assert "<th>fuel vs production [%]</th>" in text
        assert "2 runs, 0 aborted" in text
        for kind in VIOLATION_KINDS:
            assert f"<th>{kind}</th>" in text
