"""Study ``engine-sensitivity``: combustion-phase sensitivities to bore and stroke.

Reproduces thesis §4.5, Figs. 4.50–4.61, with
:func:`ptctrl.analysis.engine_sensitivity.geometry_sensitivity`: forward sensitivities of
the burned mass, turbulent speed, pressure and crank torque of the Blizard–Keck closed
cycle (Table 4.1, 3000 rpm, 0.5 g, spark 30° BTDC) with respect to bore and stroke, from
CasADi's integrator sensitivities, checked against central finite differences.

Outputs: ``sensitivity_m_b.png`` (Figs. 4.50/4.51), ``sensitivity_U_t.png`` (4.53/4.54),
``sensitivity_p.png`` (4.56/4.57), ``sensitivity_torque.png`` (4.59/4.60),
``variations.png`` (±5 % perturbations, 4.52/4.55/4.58/4.61), ``sensitivity.csv`` and
``summary.json`` (largest relative AD–FD difference per output and parameter).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ptctrl.analysis.engine_sensitivity import OUTPUTS, PARAMETERS, geometry_sensitivity
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import rad_to_deg

__all__ = ["STUDY", "run"]


def run(context: StudyContext) -> StudyOutput:
    """Compute the sensitivities and write the figures."""
    res = geometry_sensitivity(points=120 if context.quick else 480)
    files = [context.save_figure(fig, f"{name}.png") for name, fig in res.plot().items()]
    files.append(context.save_figure(res.variations_plot(), "variations.png"))
    cols = {"theta_deg": rad_to_deg(res.theta)}
    for out in OUTPUTS:
        cols[out] = res.nominal[out]
        for par in PARAMETERS:
            cols[f"d{out}_d{par}"] = res.sensitivity[out, par]
            cols[f"d{out}_d{par}_fd"] = res.finite_difference[out, par]
    csv = context.path("sensitivity.csv")
    pd.DataFrame(cols).to_csv(csv, index=False)
    files.append(csv)
    errors = {f"{o}/{p}": v for (o, p), v in res.max_relative_error.items()}
    peak = {
        f"{o}/{p}": float(res.sensitivity[o, p][np.argmax(np.abs(res.sensitivity[o, p]))])
        for o in OUTPUTS
        for p in PARAMETERS
    }
    context.progress(f"largest relative AD-FD difference {max(errors.values()):.2e}")
    summary = {
        "reproduces": STUDY.reproduces,
        "max_relative_error": errors,
        "peak_sensitivity": peak,
        "window_end_deg": float(rad_to_deg(res.theta[-1])),
    }
    files.append(context.save_json(summary, "summary.json"))
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="engine-sensitivity",
    title="Sensitivity of burned mass, turbulence, pressure and torque to bore and stroke",
    reproduces="thesis Figs. 4.50-4.61",
    run=run,
)
