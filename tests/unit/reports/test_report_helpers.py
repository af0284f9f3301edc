"""Helpers behind the pages: round-off clipping, axis labels, chatter detection."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.figure import Figure

from ptctrl.powertrain.kpi import total_variation_per_s
from ptctrl.reports.closed_loop_report import input_spikes, spike_clusters
from ptctrl.reports.html import HtmlPage, axis_labels, clip_roundoff


def _cells(page: HtmlPage) -> list[str]:
    return re.findall(r"<td>(.*?)</td>", page.render())


def test_clip_roundoff_zeroes_only_what_is_below_1e9_of_the_scale():
    assert clip_roundoff(-1.158e-15, 100.0) == 0.0
    assert clip_roundoff(-0.0, 1.0) == 0.0
    assert clip_roundoff(1e-6, 100.0) == 1e-6
    assert clip_roundoff(8.5e-10, 0.0) == 8.5e-10  # no scale: nothing to compare with


def test_table_clips_by_column_or_by_row():
    page = HtmlPage("t")
    page.table(["a", "b"], [[1.0, -1.2e-15], [-3e-14, 2.0]])
    assert _cells(page) == ["1", "0", "0", "2"]
    kpis = HtmlPage("k")
    # one quantity per row: a small residual next to a large fuel figure stays
    rows = [["fuel", 14.3, 14.5], ["residual", 8.5e-10, 3e-9]]
    kpis.table(["", "x", "y"], rows, quantities="rows")
    assert _cells(kpis) == ["fuel", "14.3", "14.5", "residual", "8.5e-10", "3e-09"]
    assert 'data-quantities="rows"' in kpis.render()


def test_figure_keeps_its_axis_labels_on_the_page():
    fig = Figure()
    ax = fig.subplots()
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [rad/s]")
    assert axis_labels(fig) == ["time [s]", "speed [rad/s]"]
    page = HtmlPage("f")
    page.figure(fig, "caption")
    assert 'data-axis-labels="[&quot;time [s]&quot;, &quot;speed [rad/s]&quot;]"' in page.render()


def test_back_link_sits_under_the_title():
    page = HtmlPage("sub")
    page.paragraph("text")
    page.back_link("../index.html")
    body = page.render()
    assert body.index('href="../index.html"') < body.index("<p>text</p>")


def test_total_variation_per_second():
    t = np.arange(0.0, 10.01, 0.1)
    assert total_variation_per_s(t, np.full_like(t, 0.3)) == 0.0
    u = np.where(np.arange(t.size) % 2 == 0, 0.0, 0.1)  # 0.1 up and down every sample
    assert total_variation_per_s(t, u) == pytest.approx(0.1 * (t.size - 1) / 10.0)
    assert total_variation_per_s(t[:1], u[:1]) == 0.0


def test_single_sample_spikes_and_their_clusters():
    t = np.arange(0.0, 20.0, 0.1)
    u = np.clip(0.01 * t, 0.0, 0.1)  # a ramp is no spike
    for k in (37, 90, 93, 96):  # 3.7 s alone, then three within 2 s
        u[k] += 0.08
    spikes = input_spikes(t, u)
    assert spikes == pytest.approx([3.7, 9.0, 9.3, 9.6])
    assert spike_clusters(spikes) == [
        pytest.approx((3.7, 3.7, 1)),
        pytest.approx((9.0, 9.6, 3)),
    ]
    step = np.where(t < 5.0, 0.0, 0.1)  # a step that stays is no spike either
    assert input_spikes(t, step).size == 0
