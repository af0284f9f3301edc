"""The demonstration run behind ``ptctrl demo``: examples simulated, plotted, indexed."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from ptctrl.examples import clutch_engagement, dynamometer_speed_hold
from ptctrl.reports import HtmlPage
from ptctrl.sim import simulate

__all__ = ["run_demo"]


def run_demo(
    out: Path, *, quick: bool = False, progress: Callable[[str], object] | None = print
) -> dict[str, object]:
    """Simulate the example rigs and write ``out/index.html`` with figures and data.

    Parameters
    ----------
    out
        Output folder (created).
    quick
        Shorter simulations.
    progress
        Called with one line per finished step (``None`` for silence).

    Returns
    -------
    dict
        Summary: per example the final values of its plotted signals and timing.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _msg: None)
    page = HtmlPage("ptctrl demo")
    page.paragraph(
        "Example rigs assembled from acausal components and simulated with mode events. "
        "Each figure is computed once; the data sit next to this page as CSV."
    )
    summary: dict[str, object] = {}
    examples = [("dynamometer", dynamometer_speed_hold()), ("clutch", clutch_engagement())]
    for i, (key, ex) in enumerate(examples, start=1):
        t_final = ex.t_final / 2 if quick else ex.t_final
        res = simulate(ex.plant, ex.params, ex.inputs, t_final, x0=ex.x0, dt=0.005)
        res.to_dataframe()[list(ex.plot_signals)].to_csv(out / f"{key}.csv")
        page.heading(ex.title)
        page.figure(res.plot(ex.plot_signals), caption=ex.title)
        page.table(
            ["event time [s]", "mode variable", "from", "to"],
            [(e.t, e.path, e.before, e.after) for e in res.events],
        )
        summary[key] = {
            "final": {s: float(res[s][-1]) for s in ex.plot_signals},
            "events": len(res.events),
            "real_time_factor": res.real_time_factor,
        }
        say(f"[{i}/{len(examples)}] {ex.title}: {res.real_time_factor:.0f}x real time")
    page.write(out / "index.html")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    say(f"wrote {out / 'index.html'}")
    return summary
