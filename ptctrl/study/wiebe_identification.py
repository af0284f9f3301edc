"""Study ``wiebe-identification``: Wiebe parameters from mass-fraction-burned curves.

Reproduces thesis §4.4, Fig. 4.49, with :func:`ptctrl.analysis.engine_identification.identify_wiebe`
(least squares on the CasADi model, optional homotopy continuation of eq. 4.57 with
``K_HT = 1``, ``Δς = 0.25``), starting, as the thesis, from ``a = m = 1``:

1. a synthetic curve of known ``a = 5, m = 2`` (60°) with 1 % Gaussian noise;
2. a synthetic curve with the thesis's identified ``a = 2.2248, m = 2.1169``;
3. the burn of the Blizard–Keck entrainment model of the closed cycle at the reference
   conditions (the role GT-Power plays in the thesis): the best Wiebe ``m`` and duration
   at the standard ``a = 5`` (``a`` and the duration cannot be identified together).

Outputs: ``fig4_49_synthetic.png``, ``fig4_49_thesis_values.png``, ``fig4_49_blizard_keck.png``,
``identification.csv`` (every fit: truth, start, result, errors, homotopy path) and
``summary.json``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ptctrl.analysis.engine_identification import identify_wiebe, synthetic_mfb
from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel
from ptctrl.plant.engine.cylinder.conditions import (
    BlizardKeckLaw,
    CycleConditions,
    CylinderGeometry,
)
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import deg_to_rad, rad_to_deg

__all__ = ["STUDY", "run"]

_SOC = deg_to_rad(-30.0)


def run(context: StudyContext) -> StudyOutput:
    """Fit the three curves with and without homotopy and write the figures."""
    theta = deg_to_rad(np.linspace(-30.0, 60.0, 61 if context.quick else 181))
    start = {"a": 1.0, "m": 1.0}
    cases = {
        "synthetic": {"a": 5.0, "m": 2.0},
        "thesis_values": {"a": 2.2248, "m": 2.1169},
    }
    rows, files = [], []
    for name, truth in cases.items():
        x = synthetic_mfb(theta, theta0=_SOC, noise=0.01, seed=11, **truth)
        for homotopy in (False, True):
            fit = identify_wiebe(theta, x, homotopy=homotopy, initial=start, fixed={"theta0": _SOC})
            rows.append(
                {
                    "case": name,
                    "homotopy": homotopy,
                    **{f"true_{k}": v for k, v in truth.items()},
                    "a": fit.values["a"],
                    "m": fit.values["m"],
                    "rms": fit.rms,
                    "error_a": fit.values["a"] / truth["a"] - 1,
                    "error_m": fit.values["m"] / truth["m"] - 1,
                    "path": [
                        (h["s"], round(h["values"]["a"], 4), round(h["values"]["m"], 4))
                        for h in fit.history
                    ],
                }
            )
        files.append(context.save_figure(fit.plot(initial=start), f"fig4_49_{name}.png"))
        context.progress(
            f"{name}: a = {fit.values['a']:.4f}, m = {fit.values['m']:.4f} (true {truth})"
        )

    sol = ClosedCycleModel("bk", burned_gas="frozen", rtol=1e-8, atol=1e-10).solve(
        CylinderGeometry(), CycleConditions(burn=BlizardKeckLaw())
    )
    keep = np.concatenate([[True], np.diff(sol.theta) > 0])
    th_bk, x_bk = sol.theta[keep], sol["x_b"][keep]
    grid = deg_to_rad(np.linspace(-30.0, 40.0, 71))
    x = np.interp(grid, th_bk, x_bk)
    # the Blizard-Keck burn ends in a slow tail, so a Wiebe law with a fixed duration fits
    # it poorly; with the standard a = 5 the fit gives its equivalent Wiebe duration and m
    bk_start = {"m": 1.0, "duration": deg_to_rad(60.0)}
    fit = identify_wiebe(
        grid,
        x,
        identify=("m", "duration"),
        homotopy=True,
        initial=bk_start,
        fixed={"theta0": _SOC, "a": 5.0},
    )
    duration = fit.values["duration"]
    rows.append(
        {
            "case": "blizard_keck",
            "homotopy": True,
            "a": fit.values["a"],
            "m": fit.values["m"],
            "rms": fit.rms,
            "duration_deg": rad_to_deg(duration),
        }
    )
    files.append(context.save_figure(fit.plot(initial=bk_start), "fig4_49_blizard_keck.png"))
    m, d = fit.values["m"], rad_to_deg(duration)
    context.progress(
        f"Blizard-Keck burn: a = 5, m = {m:.3f}, duration {d:.1f} deg, rms {fit.rms:.4f}"
    )
    csv = context.path("identification.csv")
    pd.DataFrame(rows).to_csv(csv, index=False)
    files.append(csv)
    summary = {"reproduces": STUDY.reproduces, "fits": rows}
    files.append(context.save_json(summary, "summary.json"))
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="wiebe-identification",
    title="Wiebe a and m identified by least squares and homotopy continuation",
    reproduces="thesis §4.4, Fig. 4.49",
    run=run,
)
