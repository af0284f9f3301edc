"""Study ``engine-dyno``: the four-cylinder crank-angle engine on a PMDC dynamometer.

Reproduces thesis §4.1.7 and §4.2, Figs. 4.27–4.30, with the acausal
:class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine` in the hybrid simulator (bench of
:mod:`ptctrl.examples.engine_dyno`): the PID (K_P = 50, t_I = 1 s, t_D = 5 s on rad/s)
holds 3000 rpm at wide-open throttle, MBT spark, Φ = 1.

Outputs (in the study folder):

``fig4_27_cylinder_flow.png``
    mass flow from the manifold into the cylinders and its mean per engine cycle;
``fig4_28_cylinder_mass.png``
    in-cylinder charge of the four cylinders over two cycles (firing order 1-2-4-3);
``fig4_29_speed.png``
    engine speed and reference;
``fig4_30_shaft_torque.png``
    shaft (brake) torque between engine and dynamometer with its pulsation, and the
    dynamometer current;
``cylinder_pressures.png``
    the four cylinder pressures over one cycle;
``trajectory.csv``, ``summary.json``
    main signals; mean speed error, ripple, torque, BMEP, fuel rate, settings.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from ptctrl.examples.engine_dyno import dyno_summary, engine_dyno
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import pa_to_bar, rad_to_deg, rpm_to_rad_s

__all__ = ["STUDY", "run"]

_RPM = rpm_to_rad_s(1.0)


def run(context: StudyContext) -> StudyOutput:
    """Run the bench (0.3 s quick, 1.0 s full) and write the figures and summary."""
    import matplotlib.pyplot as plt

    t_final = 0.3 if context.quick else 1.0
    example = engine_dyno(rpm=3000.0, t_final=t_final, params=context.params)
    res = example.simulate(dt=2.5e-4)
    info = dyno_summary(example, res, t_settle=0.1)
    err, tau = info["mean_speed_error_rpm"], info["shaft_torque_mean_Nm"]
    context.progress(
        f"simulated {t_final:g} s in {res.wall_time_s:.1f} s: mean speed error "
        f"{err:+.3f} rpm, shaft torque {tau:.1f} N·m"
    )
    t, files = res.t, []
    cycle = 4 * math.pi / example.w_ref

    fig, ax = plt.subplots(figsize=(7, 3.5))
    flow = res["engine.mdot_cylinders"]
    ax.plot(t, flow * 1e3, "C0", lw=0.8, label="into the cylinders")
    edges = np.arange(0.0, t[-1] + 1e-12, cycle)
    means = [np.mean(flow[(t >= a) & (t < b)]) for a, b in itertools.pairwise(edges)]
    ax.step(edges[:-1], np.array(means) * 1e3, "C3", where="post", label="mean per cycle")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("mass flow [g/s]")
    ax.set_title("Mass flow from the intake manifold (Fig. 4.27)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    files.append(context.save_figure(fig, "fig4_27_cylinder_flow.png"))

    last = t >= t[-1] - 2 * cycle
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i in (1, 2, 3, 4):
        ax.plot(t[last], res[f"engine.cyl{i}_mass"][last] * 1e3, lw=1.2, label=f"cylinder {i}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("in-cylinder charge [g]")
    ax.set_title("In-cylinder mass over two cycles (Fig. 4.28)")
    ax.legend(fontsize=8, ncol=4)
    ax.grid(True, alpha=0.3)
    files.append(context.save_figure(fig, "fig4_28_cylinder_mass.png"))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, res["engine.w"] / _RPM, "C0", lw=1.0, label="engine speed")
    ax.axhline(example.w_ref / _RPM, color="C3", ls="--", lw=1, label="reference")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [rpm]")
    ax.set_title(f"Speed held by the dynamometer, mean error {err:+.2f} rpm (Fig. 4.29)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    files.append(context.save_figure(fig, "fig4_29_speed.png"))

    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1.plot(t, res["shaft.tau"], "C0", lw=0.8, label="shaft torque")
    a1.axhline(info["shaft_torque_mean_Nm"], color="C3", ls="--", lw=1, label="mean")
    a1.set_ylabel("torque [N·m]")
    a1.legend(fontsize=8)
    a2.plot(t, res["dyno.i"], "C2", lw=0.8)
    a2.set_ylabel("dyno current [A]")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Brake torque with its pulsation (Fig. 4.30)")
    files.append(context.save_figure(fig, "fig4_30_shaft_torque.png"))

    one = t >= t[-1] - cycle
    fig, ax = plt.subplots(figsize=(7, 3.8))
    theta = rad_to_deg(res["engine.theta"][one] - res["engine.theta"][one][0])
    for i in (1, 2, 3, 4):
        ax.plot(
            theta, pa_to_bar(res[f"engine.cyl{i}_pressure"][one]), lw=1.2, label=f"cylinder {i}"
        )
    ax.set_xlabel("crank angle over the last cycle [deg]")
    ax.set_ylabel("pressure [bar]")
    ax.set_title("Cylinder pressures (firing order 1-2-4-3)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    files.append(context.save_figure(fig, "cylinder_pressures.png"))

    names = ["engine.w", "engine.theta", "shaft.tau", "dyno.i", "engine.p_m", "engine.fuel_rate"]
    names += [f"engine.cyl{i}_pressure" for i in (1, 2, 3, 4)]
    csv = context.path("trajectory.csv")
    pd.DataFrame({"t": t, **{n: res[n] for n in names}}).to_csv(csv, index=False)
    files.append(csv)
    summary = {
        "reproduces": STUDY.reproduces,
        "t_final_s": t_final,
        "parameters": dict(example.params),
        "start": example.start,
        **info,
        "events": len(res.events),
        "wall_time_s": res.wall_time_s,
    }
    files.append(context.save_json(summary, "summary.json"))
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="engine-dyno",
    title="Four-cylinder crank-angle engine held at 3000 rpm WOT by a PMDC dynamometer",
    reproduces="thesis Figs. 4.27-4.30",
    run=run,
)
