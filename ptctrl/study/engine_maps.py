"""Study ``engine-maps``: wide-open-throttle performance of the crank-angle engine.

Reproduces thesis §4.3, Figs. 4.31 and 4.45–4.48: at 1000, 2000, 3000, 4000 and 5000 rpm
(quick: 1000, 3000, 5000) the four-cylinder engine runs at WOT, MBT spark (the calibrated
law of :class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine`) and Φ = 1 on a
dynamometer that holds the speed, in the fast multi-cycle path
(:class:`~ptctrl.plant.engine.cylinder.cycle_sim.CycleResolvedEngine`), and the last
engine cycles are averaged.

Definitions: brake power ``P_b = τ̄_b ω`` (= BMEP·V_d·n/120 with n in rpm, 4.52
corrected); ``BMEP = τ̄_b·4π/V_d``; ``BSFC = ṁ_f/P_b`` (4.53); ``FMEP`` the total friction
(piston 4.41–4.44, joints, Chen–Flynn rest) and the piston part alone (4.44, the thesis's
Fig. 4.31 quantity); specific NO and CO ``ṁ_i/P_b`` from the moles leaving per cycle
(4.54/4.55 with mass, not mole fractions, as the notes correct them). The kinetic CO of
this model is far below measured engine-out CO (see :mod:`ptctrl.plant.engine.emissions.kinetics`).

Outputs: ``fig4_31_fmep.png``, ``fig4_45_brake_power.png``, ``fig4_46_bsfc.png``,
``fig4_47_specific_co.png``, ``fig4_48_specific_no.png``, ``torque_bmep.png``,
``maps.csv`` and ``summary.json``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ptctrl.plant.engine.cylinder import crank, geometry
from ptctrl.plant.engine.cylinder.burned_kinetics import kinetics_available
from ptctrl.plant.engine.cylinder.cycle_sim import CycleResolvedEngine
from ptctrl.plant.library.dynamometer import Dynamometer
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import pa_to_bar, rad_to_deg, rpm_to_rad_s

__all__ = ["SPEEDS_RPM", "STUDY", "piston_fmep", "run", "wot_point"]

#: Speeds of the full study [rpm].
SPEEDS_RPM = (1000.0, 2000.0, 3000.0, 4000.0, 5000.0)
_RPM = rpm_to_rad_s(1.0)
_M_NO, _M_CO = 30.006e-3, 28.010e-3  # kg/mol


def piston_fmep(values: dict[str, float], w: float) -> float:
    """Piston FMEP (4.44): skirt and ring friction work of the four pistons per cycle over
    the displacement [Pa] at constant speed ``w`` [rad/s]."""
    theta = np.linspace(0.0, 4 * math.pi, 2881)
    kw = {
        "mu": values["oil_viscosity"],
        "skirt_length": values["skirt_length"],
        "skirt_clearance": values["skirt_clearance"],
        "ring_length": values["ring_length"],
        "film_a1": values["film_a1"],
        "film_a2": values["film_a2"],
    }
    B, S, L = values["bore"], values["stroke"], values["rod"]
    tau = np.array([float(crank.piston_friction_torque(t, w, B, S, L, **kw)) for t in theta])
    V_d = float(geometry.displaced_volume(B, S))
    return 4 * float(np.trapezoid(tau, theta)) / (4 * V_d)


def wot_point(engine: CycleResolvedEngine, rpm: float, t_final: float) -> dict[str, float]:
    """Averages over the last cycles of a WOT run at ``rpm`` (see the module docstring)."""
    v = engine.values
    w = rpm * _RPM
    spark = v["spark_mbt_0"] + v["spark_mbt_w"] * w
    # a PI dynamometer: it only holds the speed (the derivative path of the thesis's gains
    # is too stiff for the explicit crank step of the fast path at low speed)
    load = Dynamometer(w_ref=w, td=0.0)
    res = engine.simulate(t_final, load=load, spark_advance=spark, w0=w)
    n_win = 4 * max(1, int(0.4 * res.meta["windows"] / 4))  # whole engine cycles
    last = slice(-60 * n_win, None)
    t = res.t[last]
    span = (t[-1] - t[0]) * n_win / (n_win - 1 / 60)
    cycles = res.cycles[-n_win:]
    V_tot = 4 * float(geometry.displaced_volume(v["bore"], v["stroke"]))
    tau_b = float(np.mean(res["torque_brake"][last]))
    power = tau_b * float(np.mean(res["w"][last]))
    fuel = sum(c.fuel_mass for c in cycles) / span
    out = {
        "rpm": rpm,
        "spark_deg_btdc": rad_to_deg(spark),
        "brake_torque_Nm": tau_b,
        "brake_power_kW": power / 1e3,
        "bmep_bar": pa_to_bar(tau_b * 4 * math.pi / V_tot),
        "imep_gross_bar": pa_to_bar(float(np.mean([c.imep_gross for c in cycles]))),
        "fmep_bar": pa_to_bar(float(np.mean(res["torque_friction"][last])) * 4 * math.pi / V_tot),
        "fmep_piston_bar": pa_to_bar(piston_fmep(v, w)),
        "p_max_bar": pa_to_bar(float(np.mean([c.p_max for c in cycles]))),
        "fuel_rate_g_s": fuel * 1e3,
        "bsfc_g_kWh": fuel / power * 3.6e9,
        "brake_efficiency": power / (fuel * v["LHV"]),
        "mean_speed_error_rpm": (float(np.mean(res["w"][last])) - w) / _RPM,
    }
    if engine.emissions:
        no = sum(c.no_mol for c in cycles) * _M_NO / span
        co = sum(c.co_mol for c in cycles) * _M_CO / span
        out |= {
            "no_ppm": float(np.mean([c.no_ppm for c in cycles])),
            "co_ppm": float(np.mean([c.co_ppm for c in cycles])),
            "specific_no_g_kWh": no / power * 3.6e9,
            "specific_co_g_kWh": co / power * 3.6e9,
        }
    return out


def run(context: StudyContext) -> StudyOutput:
    """Run the WOT sweep and write the figures and tables."""
    import matplotlib.pyplot as plt

    speeds = (1000.0, 3000.0, 5000.0) if context.quick else SPEEDS_RPM
    engine = CycleResolvedEngine(context.params, emissions=kinetics_available())
    rows = []
    for rpm in speeds:
        rows.append(wot_point(engine, rpm, t_final=0.25 if context.quick else 0.5))
        r = rows[-1]
        context.progress(
            f"{rpm:.0f} rpm: {r['brake_power_kW']:.1f} kW, BMEP {r['bmep_bar']:.2f} bar, "
            f"BSFC {r['bsfc_g_kWh']:.0f} g/kWh, FMEP {r['fmep_bar']:.2f} bar"
        )
    table = pd.DataFrame(rows)
    files = []

    def line(columns: list[tuple[str, str]], ylabel: str, title: str, name: str) -> None:
        fig, ax = plt.subplots(figsize=(6.5, 4.0))
        for col, label in columns:
            ax.plot(table.rpm, table[col], "o-", lw=1.4, label=label)
        ax.set_xlabel("engine speed [rpm]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        if len(columns) > 1:
            ax.legend(fontsize=8)
        files.append(context.save_figure(fig, name))

    line(
        [("fmep_bar", "total"), ("fmep_piston_bar", "piston (4.44)")],
        "FMEP [bar]",
        "Friction mean effective pressure (Fig. 4.31)",
        "fig4_31_fmep.png",
    )
    line(
        [("brake_power_kW", "brake power")],
        "brake power [kW]",
        "Brake power at WOT (Fig. 4.45)",
        "fig4_45_brake_power.png",
    )
    line(
        [("bsfc_g_kWh", "BSFC")],
        "BSFC [g/kWh]",
        "Brake specific fuel consumption (Fig. 4.46)",
        "fig4_46_bsfc.png",
    )
    line(
        [("bmep_bar", "BMEP"), ("imep_gross_bar", "gross IMEP")],
        "mean effective pressure [bar]",
        "BMEP and gross IMEP at WOT",
        "torque_bmep.png",
    )
    if "specific_no_g_kWh" in table:
        line(
            [("specific_co_g_kWh", "kinetic CO")],
            "specific CO [g/kWh]",
            "Specific CO (Fig. 4.47; far below measured engine-out CO)",
            "fig4_47_specific_co.png",
        )
        line(
            [("specific_no_g_kWh", "kinetic NO")],
            "specific NO [g/kWh]",
            "Specific NO (Fig. 4.48)",
            "fig4_48_specific_no.png",
        )
    csv = context.path("maps.csv")
    table.to_csv(csv, index=False)
    files.append(csv)
    summary = {"reproduces": STUDY.reproduces, "points": rows, "emissions": engine.emissions}
    files.append(context.save_json(summary, "summary.json"))
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="engine-maps",
    title="WOT brake power, BMEP, BSFC, specific NO/CO and FMEP of the crank-angle engine",
    reproduces="thesis Figs. 4.31, 4.45-4.48",
    run=run,
)
