"""The main job behind ``ptctrl demo``: damping report, closed loop, index page.

Everything on built-in defaults, written to one folder:

- ``damping/``: the converter's frequency-response report (thesis §3.3);
- ``closed_loop/``: the MVEM powertrain driven over a UDDS segment by the rule-based
  baseline and — when the MPC package provides it — the throttle MPC, with KPIs;
- ``rigs/``: two small component-level examples (dynamometer, clutch engagement);
- ``index.html`` linking them.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from ptctrl.reports import HtmlPage

__all__ = ["run_demo"]


def _controllers(cycle, params):  # type: ignore[no-untyped-def]
    """Baseline, plus the throttle MPC when the MPC package registers one."""
    from ptctrl.powertrain import baseline_controller

    out = {"baseline": baseline_controller(cycle, params)}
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
    write_damping_report(analysis, out / "damping")
    summary["damping"] = {
        mode: [[float(p.real), float(p.imag)] for p in m.model.poles()]
        for mode, m in analysis.modes.items()
    }

    duration = 40.0 if quick else 120.0
    cycle = load_cycle("udds").segment(0.0, duration)
    params = default_parameters()
    plant = build_powertrain()
    runs = {}
    for name, controller in _controllers(cycle, params).items():
        say(f"[2/3] closed loop on {cycle.name}: {name} ...")
        runs[name] = run_cycle(cycle, plant=plant, controller=controller, dt=0.1)
    write_closed_loop_report(runs, out / "closed_loop")
    summary["closed_loop"] = {n: r.kpis.to_dict() for n, r in runs.items()}

    say("[3/3] component rigs ...")
    rigs = _rigs(out / "rigs", quick)
    summary["rigs"] = rigs

    page = HtmlPage("ptctrl demo")
    page.paragraph(
        "Built-in defaults: the Honda CR-V torque converter of thesis Table 3.1 and the "
        "compact sedan of Tables 3.3, 3.4, 4.1 and 5.1, assembled from acausal components."
    )
    page.link("damping/index.html", "Torque-converter damping per mode (report)")
    page.link("closed_loop/index.html", f"Closed loop on {cycle.name} (report)")
    page.link("rigs/index.html", "Component rigs: dynamometer speed hold, clutch engagement")
    page.heading("Closed-loop key figures")
    page.table(
        ["controller", "fuel [L/100 km]", "speed RMS error [km/h]", "shifts", "real-time x"],
        [
            (
                n,
                r.kpis.fuel_l_per_100km,
                r.kpis.speed_rms_error_kmh,
                r.kpis.shifts,
                r.kpis.real_time_factor,
            )
            for n, r in runs.items()
        ],
    )
    page.write(out / "index.html")
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    say(f"wrote {out / 'index.html'}")
    return summary


def _rigs(out: Path, quick: bool) -> dict[str, object]:
    from ptctrl.examples import clutch_engagement, dynamometer_speed_hold
    from ptctrl.sim import simulate

    out.mkdir(parents=True, exist_ok=True)
    page = HtmlPage("Component rigs")
    summary: dict[str, object] = {}
    for key, ex in (("dynamometer", dynamometer_speed_hold()), ("clutch", clutch_engagement())):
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
        }
    page.write(out / "index.html")
    return summary
