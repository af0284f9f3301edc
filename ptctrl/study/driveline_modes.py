"""Study ``driveline-modes``: driveline vibration modes per gear, lock-up open vs locked.

Writes the report of ``ptctrl report driveline`` (``index.html``, ``driveline.json``) and,
on top, checks the linear models against the nonlinear hybrid plant in the time domain: a
tip-in (a step of engine torque) in each gear with the converter locked and open, simulated
with the full plant and compared with the linear step response (``tip_in.png``). The quick
run does the tip-in in first gear only.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ptctrl.analysis.converter_validation import StepCheck, step_check
from ptctrl.analysis.driveline_modes import (
    ACCELERATION,
    ENGINE_TORQUE,
    DrivelineAnalysis,
    driveline_modes,
    driveline_plant,
)
from ptctrl.plant import Plant
from ptctrl.reports.driveline_report import write_driveline_report
from ptctrl.study.base import Study, StudyContext, StudyOutput

__all__ = ["STUDY", "TIP_IN_TORQUE", "tip_in_checks"]

#: Engine-torque step of the tip-in runs [N·m] (the cruise torque is 6–20 N·m).
TIP_IN_TORQUE = 5.0
#: Simulated time after the tip-in [s].
TIP_IN_DURATION = 3.0


def tip_in_checks(
    analysis: DrivelineAnalysis,
    gears: tuple[str, ...],
    *,
    step: float = TIP_IN_TORQUE,
    plant: Plant | None = None,
) -> dict[tuple[str, str], StepCheck]:
    """Nonlinear vs linear response of ``vehicle.a`` to an engine-torque step ``step`` [N·m]
    from each analysed cruise point in ``gears`` (``plant``: the analysis's
    :func:`~ptctrl.analysis.driveline_modes.driveline_plant`, built if None)."""
    plant = plant or driveline_plant()
    out = {}
    for (gear, lockup), case in analysis.cases.items():
        if gear not in gears:
            continue
        out[(gear, lockup)] = step_check(
            plant,
            case.model,
            ENGINE_TORQUE,
            step=step,
            outputs=[ACCELERATION],
            t_final=TIP_IN_DURATION,
            samples=300,
        )
    return out


def _tip_in_figure(checks: dict[tuple[str, str], StepCheck]) -> Figure:
    gears = sorted({g for g, _ in checks})
    fig, axes = plt.subplots(len(gears), 1, figsize=(7.5, 2.4 * len(gears) + 0.6), squeeze=False)
    colors = {"locked": "C3", "open": "C0"}
    for ax, gear in zip(axes[:, 0], gears, strict=True):
        for (g, lockup), chk in checks.items():
            if g != gear:
                continue
            ax.plot(chk.t, chk.nonlinear[ACCELERATION], color=colors[lockup], label=lockup)
            ax.plot(chk.t, chk.linear[ACCELERATION], "k:", lw=1.0)
        ax.set_ylabel("Δa [m/s²]")
        ax.set_title(f"gear {gear}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(title="converter (dotted: linear)", fontsize=8, title_fontsize=8)
    axes[-1, 0].set_xlabel("time after the torque step [s]")
    step = next(iter(checks.values())).step
    fig.suptitle(f"Tip-in: engine torque +{step:g} N·m, nonlinear hybrid plant vs linear model")
    fig.tight_layout()
    return fig


def _run(ctx: StudyContext) -> StudyOutput:
    plant = driveline_plant()
    analysis = driveline_modes(ctx.params or None, plant=plant)
    index = write_driveline_report(analysis, ctx.out)
    files = [index, ctx.path("driveline.json")]
    files.append(ctx.save_figure(analysis.plot_bode(), "bode.png"))
    files.append(ctx.save_figure(analysis.plot_modes(), "modes.png"))
    ctx.progress("driveline modes: report written")
    gears = analysis.gears[:1] if ctx.quick else analysis.gears
    checks = tip_in_checks(analysis, gears, plant=plant)
    files.append(ctx.save_figure(_tip_in_figure(checks), "tip_in.png"))
    summary: dict[str, object] = {}
    for row in analysis.table():
        key = f"gear{row['gear']}_{row['lockup']}"
        summary[f"{key}_shuffle_hz"] = row["shuffle_hz"]
        summary[f"{key}_shuffle_zeta"] = row["shuffle_zeta"]
        summary[f"{key}_tip_in_mode_zeta"] = row["response_zeta"]
        summary[f"{key}_resonance_db"] = row["resonance_db"]
    for (gear, lockup), chk in checks.items():
        summary[f"gear{gear}_{lockup}_tip_in_linear_error"] = chk.error[ACCELERATION]
        summary[f"gear{gear}_{lockup}_tip_in_peak_m_s2"] = float(
            np.max(np.abs(chk.nonlinear[ACCELERATION]))
        )
    files.append(ctx.save_json(summary, "summary.json"))
    worst = max(chk.error[ACCELERATION] for chk in checks.values())
    ctx.progress(f"driveline modes: tip-in checks, largest linear/nonlinear error {worst:.1%}")
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="driveline-modes",
    title="Driveline modes per gear, lock-up open vs locked, and tip-in responses",
    reproduces="thesis §6.2 (driveline vibration analysis: shuffle mode, Bode engine torque "
    "to vehicle acceleration)",
    run=_run,
)
