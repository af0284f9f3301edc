"""The main job behind ``ptctrl demo``: damping report, closed loop, index page.

Everything on built-in defaults, written to one folder:

- ``damping/``: the converter's frequency-response report (thesis §3.3);
- ``closed_loop/``: the MVEM powertrain driven over a UDDS segment by the rule-based
  baseline and — when the MPC package provides it — the throttle MPC, with KPIs;
- ``rigs/``: two small component-level examples (dynamometer, clutch engagement);
- ``index.html`` linking them and ``summary.json``; every subpage links back to it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from ptctrl.reports import HtmlPage

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ptctrl.cycles import DriveCycle
    from ptctrl.examples import Example
    from ptctrl.sim import Controller
    from ptctrl.sim.result import SimulationResult

__all__ = ["THESIS_TITLE", "run_demo"]

#: The thesis whose sections, tables and figures the pages cite ("thesis Table 3.1").
THESIS_TITLE = "Acausal Powertrain Modelling with Application to Model-based Powertrain Control"

_BACK = "../index.html"


def _controllers(cycle: DriveCycle, params: Mapping[str, float]) -> dict[str, Controller]:
    """Baseline, plus the throttle MPC when the MPC package registers one."""
    from ptctrl.powertrain import baseline_controller

    out: dict[str, Controller] = {"baseline": baseline_controller(cycle, params)}
    try:
        from ptctrl.evaluation.registry import ControllerContext, make_controller
    except ImportError:  # the MPC layer is optional for the demo
        return out
    out["throttle-mpc"] = make_controller(
        "throttle-mpc", ControllerContext(cycle=cycle, params=params, dt=0.1)
    )
    return out


def run_demo(
    out: Path, *, quick: bool = False, progress: Callable[[str], object] | None = print
) -> dict[str, object]:
    """Run the demonstration into ``out`` and return a JSON-able summary.

    Parameters
    ----------
    out
        Output folder (created).
    quick
        Shorter runs (reduced frequency sweep, 40 s instead of 120 s of UDDS).
    progress
        Called with one line per finished step (``None`` for silence).
    """
    from ptctrl.analysis.converter_damping import converter_damping
    from ptctrl.cycles import load_cycle
    from ptctrl.powertrain import build_powertrain, default_parameters, run_cycle
    from ptctrl.reports.closed_loop_report import write_closed_loop_report
    from ptctrl.reports.damping_report import write_damping_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _msg: None)
    summary: dict[str, object] = {}

    say("[1/3] torque-converter damping report (three modes, linear vs nonlinear) ...")
    analysis = converter_damping(quick=quick)
    write_damping_report(analysis, out / "damping", index=_BACK)
    summary["damping"] = {
        mode: [[float(p.real), float(p.imag)] for p in m.model.poles()]
        for mode, m in analysis.modes.items()
    }

    duration = 40.0 if quick else 120.0
    cycle = load_cycle("udds").segment(0.0, duration)
    params = default_parameters()
    plant = build_powertrain()
    runs = {}
    cpu_s = {}
    for name, controller in _controllers(cycle, params).items():
        say(f"[2/3] closed loop on {cycle.name}: {name} ...")
        cpu0 = time.process_time()
        runs[name] = run_cycle(cycle, plant=plant, controller=controller, dt=0.1)
        cpu_s[name] = time.process_time() - cpu0
    write_closed_loop_report(runs, out / "closed_loop", index=_BACK)
    summary["closed_loop"] = {
        n: r.kpis.to_dict() | {"cpu_time_s": cpu_s[n]} for n, r in runs.items()
    }

    say("[3/3] component rigs ...")
    rigs = _rigs(out / "rigs", quick)
    summary["rigs"] = rigs

    page = HtmlPage("ptctrl demo")
    page.paragraph(
        "Built-in defaults: the Honda CR-V torque converter of thesis Table 3.1 and the "
        "compact sedan of Tables 3.3, 3.4, 4.1 and 5.1, assembled from acausal components. "
        f'"Thesis" is "{THESIS_TITLE}", the thesis the package implements; its section, '
        "table and figure numbers are the ones cited on these pages (the copy the package "
        "was built from names no author)."
    )
    page.link("damping/index.html", "Torque-converter damping per mode (report)")
    page.link("closed_loop/index.html", f"Closed loop on {cycle.name} (report)")
    page.link("rigs/index.html", "Component rigs: dynamometer speed hold, clutch engagement")
    page.link("summary.json", "summary.json: poles, closed-loop KPIs and rig results")
    page.heading("Closed-loop key figures")
    page.table(
        [
            "controller",
            "fuel [L/100 km]",
            "speed RMS error [km/h]",
            "shifts",
            "simulated [s]",
            "wall time [s]",
            "CPU time [s]",
            "real-time factor [1]",
        ],
        [
            (
                n,
                r.kpis.fuel_l_per_100km,
                r.kpis.speed_rms_error_kmh,
                r.kpis.shifts,
                float(r.cycle.duration),
                r.kpis.wall_time_s,
                cpu_s[n],
                r.kpis.real_time_factor,
            )
            for n, r in runs.items()
        ],
    )
    page.paragraph(
        "Real-time factor: simulated time divided by the wall-clock time of the closed "
        "loop (plant integration and controller together); above 1 the run is faster than "
        "real time. CPU time: processor time the process spent on the run (the closed loop "
        "with its initial state and KPIs). A CPU time well below the wall time means the "
        "run waited for the processor (a shared machine), so its real-time factor "
        "understates the code's speed.",
        note=True,
    )
    page.write(out / "index.html")
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    say(f"wrote {out / 'index.html'}")
    return summary


def _rig_figure(ex: Example, res: SimulationResult) -> Figure:
    """One panel per signal with its physical label and unit; events as dotted lines."""
    from matplotlib.figure import Figure

    names = list(ex.plot_signals)
    fig = Figure(figsize=(7, 1.8 * len(names) + 0.6))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names, strict=True):
        ax.plot(res.t, res[name], lw=1.2)
        ax.set_ylabel(ex.signal_labels.get(name, name), fontsize=8)
        ax.grid(True, alpha=0.3)
        for ev in res.events:
            ax.axvline(ev.t, color="0.6", lw=0.6, ls=":")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def _rigs(out: Path, quick: bool) -> dict[str, object]:
    from ptctrl.examples import clutch_engagement, dynamometer_speed_hold
    from ptctrl.sim import simulate

    out.mkdir(parents=True, exist_ok=True)
    page = HtmlPage("Component rigs")
    page.back_link(_BACK)
    summary: dict[str, object] = {}
    for key, ex in (("dynamometer", dynamometer_speed_hold()), ("clutch", clutch_engagement())):
        t_final = ex.t_final / 2 if quick else ex.t_final
        res = simulate(ex.plant, ex.params, ex.inputs, t_final, x0=ex.x0, dt=0.005)
        res.to_dataframe()[list(ex.plot_signals)].to_csv(out / f"{key}.csv")
        page.heading(ex.title)
        if ex.description:
            page.paragraph(ex.description)
        page.figure(_rig_figure(ex, res), caption=ex.title)
        page.link(f"{key}.csv", f"{key}.csv: the plotted signals every 5 ms")
        if res.events:
            page.table(
                ["event time [s]", "mode variable", "from", "to"],
                [(e.t, e.path, e.before, e.after) for e in res.events],
            )
        else:
            page.paragraph("No mode switches during the run.", note=True)
        summary[key] = {
            "final": {s: float(res[s][-1]) for s in ex.plot_signals},
            "events": len(res.events),
        }
    page.write(out / "index.html")
    return summary
