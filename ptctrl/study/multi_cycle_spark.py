"""Study ``multi-cycle-spark``: consecutive cycles with different spark advance.

Reproduces thesis Fig. 4.26: the four-cylinder engine at 3000 rpm WOT on the dynamometer
(fast multi-cycle path, :class:`~ptctrl.plant.engine.cylinder.cycle_sim.CycleResolvedEngine`)
with a spark advance that changes every engine cycle (latched by each cylinder at its
cycle start), so consecutive cycles of a cylinder burn with different spark. The pressure
of cylinder 1 from IVC to EVO of each cycle is drawn on one crank-angle axis.

Outputs: ``fig4_26_consecutive_cycles.png``, ``cycles.csv`` (every cylinder cycle: spark,
IMEP, peak pressure and its angle, exhaust temperature) and ``summary.json``.
"""

from __future__ import annotations

import math

from ptctrl.plant.engine.cylinder.cycle_sim import CycleResolvedEngine
from ptctrl.plant.library.dynamometer import Dynamometer
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import deg_to_rad, pa_to_bar, rad_to_deg, rpm_to_rad_s

__all__ = ["SPARK_SEQUENCE_DEG", "STUDY", "run"]

#: Spark advance of consecutive engine cycles [deg BTDC].
SPARK_SEQUENCE_DEG = (10.0, 40.0, 25.0, 0.0, 50.0, 25.0)
_W = rpm_to_rad_s(3000)


def run(context: StudyContext) -> StudyOutput:
    """Run the spark sequence and write the figure and table."""
    import matplotlib.pyplot as plt

    n = 4 if context.quick else len(SPARK_SEQUENCE_DEG)
    cycle = 4 * math.pi / _W
    seq = SPARK_SEQUENCE_DEG[:n]

    def spark(t: float) -> float:
        # engine cycle k: cylinder 1 starts it at k·cycle, cylinders 2, 4, 3 a quarter, half
        # and three quarters of a cycle later; switching 1/8 cycle early gives all four seq[k]
        return deg_to_rad(seq[min(int(t / cycle + 0.125), n - 1)])

    engine = CycleResolvedEngine(context.params)
    res = engine.simulate(n * cycle - 1e-9, load=Dynamometer(w_ref=_W), spark_advance=spark)
    psi = rad_to_deg(res.pressure_angles())
    fig, ax = plt.subplots(figsize=(9, 4))
    rows = []
    for c in res.cycles:
        rows.append(
            {
                "cylinder": c.cylinder,
                "t_start_s": c.t_start,
                "spark_deg_btdc": rad_to_deg(c.spark_advance),
                "imep_gross_bar": pa_to_bar(c.imep_gross),
                "p_max_bar": pa_to_bar(c.p_max),
                "theta_p_max_deg_atdc": rad_to_deg(c.theta_p_max),
                "T_exhaust_K": c.T_exhaust,
            }
        )
        if c.cylinder == 1:
            k = round(c.t_start / cycle)
            ax.plot(
                720 * k + 360 + psi,
                pa_to_bar(c.pressure),
                lw=1.4,
                label=f"cycle {k + 1}: spark {rad_to_deg(c.spark_advance):.0f}° BTDC",
            )
    ax.set_xlabel("crank angle of cylinder 1 [deg], 0 = intake TDC of the first cycle")
    ax.set_ylabel("pressure [bar]")
    ax.set_title("Consecutive cycles with different spark advance (Fig. 4.26)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    files = [context.save_figure(fig, "fig4_26_consecutive_cycles.png")]
    import pandas as pd

    table = pd.DataFrame(rows)
    csv = context.path("cycles.csv")
    table.to_csv(csv, index=False)
    files.append(csv)
    cyl1 = table[table.cylinder == 1]
    context.progress(
        "cylinder 1 peak pressures "
        + ", ".join(
            f"{s:.0f}°: {p:.1f} bar"
            for s, p in zip(cyl1.spark_deg_btdc, cyl1.p_max_bar, strict=True)
        )
    )
    summary = {
        "reproduces": STUDY.reproduces,
        "spark_sequence_deg": list(seq),
        "cylinder_1": cyl1.to_dict("records"),
    }
    files.append(context.save_json(summary, "summary.json"))
    return StudyOutput(files=tuple(files), summary=summary)


STUDY = Study(
    name="multi-cycle-spark",
    title="Consecutive engine cycles with different spark advance in one run",
    reproduces="thesis Fig. 4.26",
    run=run,
)
