"""Study ``lockup``: lock-up clutch vs open converter under the same throttle ramp.

The thesis (§3.4.1) ramps the throttle to half open. With this package's mean-value engine
a half-open throttle barely throttles the engine, so its power rises with speed; locking
the converter lowers the engine speed by the converter slip and, at that throttle, costs
more engine power than it saves in converter loss (the run shows it). The lock-up gain the
thesis reports appears where the engine is throttled — the throttle flow is choked, the
air (and fuel) flow does not depend on engine speed, and the lower speed only cuts
friction and pumping — so the study ramps to a cruise throttle of 0.12 instead.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ptctrl.controllers import PedalProfile
from ptctrl.powertrain.scenarios import ramp, run_profile
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import m_s_to_kmh

__all__ = ["STUDY", "lockup_comparison"]

#: Throttle ramp from closed to a throttled cruise opening (see the module docstring).
THROTTLE = ramp(0.0, 10.0, 0.0, 0.12)
ENGAGE_AT = 15.0


def lockup_comparison(t_final: float, params=None):
    """``(open, locked)`` closed-loop results; lock-up engages at ``ENGAGE_AT`` seconds."""
    open_run = run_profile(PedalProfile(throttle=THROTTLE), t_final, params=params)
    locked_run = run_profile(
        PedalProfile(throttle=THROTTLE, lockup_at=ENGAGE_AT), t_final, params=params
    )
    return open_run.result, locked_run.result


def _run(ctx: StudyContext) -> StudyOutput:
    t_final = 25.0 if ctx.quick else 40.0
    open_res, locked_res = lockup_comparison(t_final, ctx.params)
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for res, label in ((open_res, "converter open"), (locked_res, "lock-up engaged")):
        ax[0].plot(res.t, m_s_to_kmh(res["vehicle.v"]), label=label)
        ax[1].plot(res.t, res["vehicle.a"], label=label)
    ax[0].set_ylabel("speed [km/h]")
    ax[1].set_ylabel("acceleration [m/s²]")
    ax[1].set_xlabel("time [s]")
    ax[0].legend()
    for a in ax:
        a.grid(True, alpha=0.3)
        a.axvline(ENGAGE_AT, color="0.5", ls=":")
    fig.suptitle("Lock-up clutch effect (thesis Figs. 3.36-3.37)")
    files = [ctx.save_figure(fig, "lockup.png")]
    window = (locked_res.t > ENGAGE_AT) & (locked_res.t < ENGAGE_AT + 2.0)
    before = (locked_res.t > ENGAGE_AT - 2.0) & (locked_res.t < ENGAGE_AT)
    summary = {
        "speed_end_open_kmh": float(m_s_to_kmh(open_res["vehicle.v"][-1])),
        "speed_end_locked_kmh": float(m_s_to_kmh(locked_res["vehicle.v"][-1])),
        "velocity_gain_kmh": float(
            m_s_to_kmh(locked_res["vehicle.v"][-1] - open_res["vehicle.v"][-1])
        ),
        "acceleration_peak_at_engagement_m_s2": float(np.max(locked_res["vehicle.a"][window])),
        "acceleration_before_engagement_m_s2": float(np.mean(locked_res["vehicle.a"][before])),
    }
    files.append(ctx.save_json(summary, "summary.json"))
    ctx.progress(f"lock-up: +{summary['velocity_gain_kmh']:.1f} km/h at the same throttle")
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="lockup",
    title="Lock-up clutch vs open converter under the same throttle ramp",
    reproduces="thesis Figs. 3.36-3.37",
    run=_run,
)
