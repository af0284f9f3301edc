"""Study ``tc-sensitivity``: the converter characteristic and its parameter sensitivity.

Reproduces thesis Figs. 3.4–3.5 (torque ratio and capacity factor vs speed ratio, here
with efficiency and the stator state, and the reverse-flow branch) and §3.2's sensitivity
study, Figs. 3.13–3.24: flow area, pump/turbine/stator radius and turbine/stator exit
angle each scaled by −50 … +50 % with the others nominal, efficiency and capacity factor
vs speed ratio, and the shift of the coupling point. Everything is computed from the
assembled plant by :mod:`ptctrl.analysis.converter_characteristic` (batched trims).

Outputs (in the study folder):

``characteristic.png``, ``characteristic.csv``, ``characteristic.json``
    the nominal characteristic (figure, every point and signal, and the JSON schema of
    :meth:`~ptctrl.analysis.ConverterCharacteristic.to_json_dict`);
``fig3_13_efficiency_A.png`` … ``fig3_24_capacity_factor_alpha_s.png``
    the twelve sensitivity figures, one line per level;
``sensitivity.csv``
    efficiency, capacity factor and torque ratio of every case and speed ratio;
``coupling_shift.csv``
    coupling point, its shift from nominal and stall TR/K per parameter and level, with a
    note where a figure is missing (NaN);
``summary.json``
    nominal key figures, the coupling table, the thesis's statements checked against the
    model, point counts and wall times;
``index.html``
    everything above on one page.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ptctrl.analysis.converter_characteristic import (
    DEFAULT_FORWARD_SPEED_RATIOS,
    DEFAULT_REVERSE_SPEED_RATIOS,
    PARAMETER_LABELS,
    THESIS_FIGURES,
    ConverterCharacteristic,
    SensitivityResult,
    converter_characteristic,
    converter_sensitivity,
)
from ptctrl.reports.html import HtmlPage
from ptctrl.study.base import Study, StudyContext, StudyOutput

__all__ = ["STUDY", "run", "speed_ratio_grids", "thesis_statements"]

#: Pump speed of the study [rad/s].
PUMP_SPEED = 200.0


def speed_ratio_grids(quick: bool) -> tuple[np.ndarray, np.ndarray]:
    """Drive and overrun speed ratios of the full (96 + 30) or quick (20 + 8) run."""
    if not quick:
        return DEFAULT_FORWARD_SPEED_RATIOS, DEFAULT_REVERSE_SPEED_RATIOS
    return np.round(np.linspace(0.0, 0.95, 20), 12), np.round(np.linspace(1.05, 2.5, 8), 12)


def _monotone(values: np.ndarray) -> bool | None:
    """True if strictly increasing, False if not, None if fewer than two finite values."""
    finite = values[np.isfinite(values)]
    if finite.size < 2:
        return None
    return bool(np.all(np.diff(finite) > 0.0))


def thesis_statements(result: SensitivityResult) -> dict[str, Any]:
    """Check thesis §3.2's statements against the model.

    * "the coupling point occurs at a higher speed ratio by increasing the pump radius"
      (Fig. 3.15), and "moves to the lower value by increasing the stator radius"
      (Fig. 3.19): the coupling point over the ±10 %, ±20 % levels and nominal.
    * "the capacity factor is more sensitive than efficiency to the flow area": the
      largest relative change of each over the speed-ratio grid.

    Returns
    -------
    dict
        Each statement with the model's numbers and ``holds`` (True/False/None when the
        model gives too few finite numbers).
    """
    out: dict[str, Any] = {}
    inner = [j for j, lev in enumerate(result.levels) if abs(lev) <= 0.2 + 1e-12]
    order = sorted(inner, key=lambda j: result.levels[j])
    for name, sign, text in (
        ("r_p", +1, "coupling point rises with the pump radius"),
        ("r_s", -1, "coupling point falls with the stator radius"),
    ):
        if name not in result.parameters:
            continue
        i = result.parameters.index(name)
        levels = [result.levels[j] for j in order]
        points = [float(result.coupling_point[i, j]) for j in order]
        pairs = sorted([*zip(levels, points, strict=True), (0.0, result.nominal.coupling_point)])
        seq = np.array([sign * c for _, c in pairs])
        out[f"{name}_coupling"] = {
            "statement": text,
            "levels": [lev for lev, _ in pairs],
            "coupling_points": [c if math.isfinite(c) else None for _, c in pairs],
            "holds": _monotone(seq),
        }
    if "A" in result.parameters:
        i = result.parameters.index("A")
        with np.errstate(all="ignore"):
            d_eta = np.nanmax(np.abs(result.efficiency[i] / result.nominal.efficiency - 1.0))
            d_k = np.nanmax(
                np.abs(result.capacity_factor[i] / result.nominal.capacity_factor - 1.0)
            )
        out["A_capacity_vs_efficiency"] = {
            "statement": "capacity factor more sensitive than efficiency to the flow area",
            "max_relative_change_efficiency": float(d_eta),
            "max_relative_change_capacity_factor": float(d_k),
            "holds": bool(d_k > d_eta),
        }
    return out


def _figure_name(parameter: str, quantity: str) -> str:
    numbers = THESIS_FIGURES.get(parameter)
    prefix = ""
    if numbers:
        prefix = f"fig3_{numbers[0] if quantity == 'efficiency' else numbers[1]}_"
    return f"{prefix}{quantity}_{parameter}.png"


def _html(
    context: StudyContext,
    ch: ConverterCharacteristic,
    sens: SensitivityResult,
    summary: dict[str, Any],
) -> Path:
    page = HtmlPage("Torque converter characteristic and sensitivity (thesis §3.1–3.2)")
    page.paragraph(
        f"Steady states of the assembled converter plant at w_p = {ch.w_p:g} rad/s, stator "
        "locked or free by the one-way clutch rule; batched trims "
        f"({summary['points']['sensitivity_solved']} sensitivity steady states in "
        f"{summary['points']['sensitivity_batched_calls']} batched calls, "
        f"{summary['wall_time_s']['sensitivity']:.2f} s)."
    )
    page.heading("Nominal characteristic (Figs. 3.4–3.5)")
    page.table(
        ["figure", "value"],
        [(k, v if v is not None else "—") for k, v in ch.summary().items()],
    )
    page.figure(ch.plot(), "TR, K, efficiency and stator state vs speed ratio")
    page.heading("Coupling point shift (§3.2)")
    table = sens.coupling_table()
    page.table(
        ["parameter", "level", "value", "coupling point", "shift", "stall TR", "stall K", "note"],
        [
            (
                r.parameter,
                f"{r.level:+.0%}",
                float(r.value),
                float(r.coupling_point),
                float(r.coupling_shift),
                float(r.stall_torque_ratio),
                float(r.stall_capacity_factor),
                r.note,
            )
            for r in table.itertuples()
        ],
    )
    page.heading("Thesis statements checked")
    for item in summary["thesis_statements"].values():
        page.paragraph(f"{item['statement']}: {'holds' if item['holds'] else 'does not hold'}")
    page.heading("Sensitivity figures (Figs. 3.13–3.24)")
    for name in sens.parameters:
        for quantity in ("efficiency", "capacity_factor"):
            label = quantity.replace("_", " ")
            page.link(
                _figure_name(name, quantity), f"{label} vs SR, {PARAMETER_LABELS.get(name, name)}"
            )
    return page.write(context.path("index.html"))


def run(context: StudyContext) -> StudyOutput:
    """Run the study into ``context.out`` (see the module docstring for the files)."""
    forward, reverse = speed_ratio_grids(context.quick)
    params = dict(context.params)
    files: list[Path] = []

    t0 = time.perf_counter()
    ch = converter_characteristic(params, np.concatenate([forward, reverse]), w_p=PUMP_SPEED)
    t_char = time.perf_counter() - t0
    context.progress(
        f"characteristic: {len(ch)} points, stall TR {ch.stall_torque_ratio:.4f}, stall K "
        f"{ch.stall_capacity_factor:.3f} rad/s/sqrt(N*m), coupling point SR "
        f"{ch.coupling_point:.5f}, peak efficiency {ch.peak_efficiency:.4f} "
        f"({t_char:.2f} s)"
    )
    files.append(context.save_figure(ch.plot(), "characteristic.png"))
    ch.to_dataframe().to_csv(context.path("characteristic.csv"), index=False)
    files.append(context.path("characteristic.csv"))
    files.append(context.save_json(ch.to_json_dict(), "characteristic.json"))

    t0 = time.perf_counter()
    sens = converter_sensitivity(params, speed_ratios=forward, w_p=PUMP_SPEED)
    t_sens = time.perf_counter() - t0
    n_cases = len(sens.parameters) * len(sens.levels)
    context.progress(
        f"sensitivity: {n_cases} cases x {sens.speed_ratio.size} speed ratios, "
        f"{sens.solved_points} steady states in {sens.batched_calls} batched calls "
        f"({t_sens:.2f} s)"
    )
    for name in sens.parameters:
        for quantity in ("efficiency", "capacity_factor"):
            files.append(
                context.save_figure(sens.plot(name, quantity), _figure_name(name, quantity))
            )
    context.progress(f"sensitivity: {2 * len(sens.parameters)} figures written")
    sens.to_dataframe().to_csv(context.path("sensitivity.csv"), index=False)
    files.append(context.path("sensitivity.csv"))
    table = sens.coupling_table()
    table.to_csv(context.path("coupling_shift.csv"), index=False)
    files.append(context.path("coupling_shift.csv"))

    statements = thesis_statements(sens)
    records = [
        {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
        for r in table.to_dict(orient="records")
    ]
    summary: dict[str, Any] = {
        "study": STUDY.name,
        "reproduces": STUDY.reproduces,
        "quick": context.quick,
        "parameter_overrides": params,
        "pump_speed": PUMP_SPEED,
        "characteristic": ch.summary(),
        "coupling_table": records,
        "thesis_statements": statements,
        "points": {
            "characteristic": len(ch),
            "sensitivity_cases": n_cases,
            "sensitivity_speed_ratios": int(sens.speed_ratio.size),
            "sensitivity_solved": sens.solved_points,
            "sensitivity_batched_calls": sens.batched_calls,
        },
        "wall_time_s": {"characteristic": t_char, "sensitivity": t_sens},
    }
    files.append(context.save_json(summary, "summary.json"))
    files.append(_html(context, ch, sens, summary))
    for item in statements.values():
        verdict = {True: "holds", False: "does NOT hold", None: "undecided"}[item["holds"]]
        context.progress(f"thesis: {item['statement']}: {verdict}")
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="tc-sensitivity",
    title="Torque converter characteristic and parameter sensitivity",
    reproduces="thesis Figs. 3.4-3.5, 3.13-3.24",
    run=run,
)
