"""Study ``engine-braking``: throttle released, converter flow reverses; vs neutral."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ptctrl.controllers import PedalProfile
from ptctrl.powertrain.scenarios import run_profile
from ptctrl.study.base import Study, StudyContext, StudyOutput
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

__all__ = ["RELEASE_AT", "STUDY", "engine_braking_comparison"]

RELEASE_AT = 20.0


def _throttle(t: float) -> float:
    """Ramp from closed to half open over 10 s, hold, release at ``RELEASE_AT``."""
    if t >= RELEASE_AT:
        return 0.0
    return 0.5 * min(t / 10.0, 1.0)


def engine_braking_comparison(t_final: float, params=None):
    """``(in_gear, neutral)`` results: coasting in gear vs in neutral after the release."""
    in_gear = run_profile(PedalProfile(throttle=_throttle), t_final, params=params)
    neutral = run_profile(
        PedalProfile(throttle=_throttle, neutral_at=RELEASE_AT), t_final, params=params
    )
    return in_gear.result, neutral.result


def _run(ctx: StudyContext) -> StudyOutput:
    t_final = 32.0 if ctx.quick else 45.0
    gear_res, neutral_res = engine_braking_comparison(t_final, ctx.params)
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    ax[0].plot(gear_res.t, gear_res["converter.Q"] * 1e3)
    ax[0].axhline(0.0, color="k", lw=0.6)
    ax[0].set_ylabel("converter flow [L/s]")
    for res, label in ((gear_res, "engine braking (in gear)"), (neutral_res, "neutral")):
        ax[1].plot(res.t, rad_s_to_rpm(res["engine.w"]), label=label)
        ax[2].plot(res.t, m_s_to_kmh(res["vehicle.v"]), label=label)
    ax[1].set_ylabel("engine [rpm]")
    ax[2].set_ylabel("speed [km/h]")
    ax[2].set_xlabel("time [s]")
    ax[1].legend()
    for a in ax:
        a.grid(True, alpha=0.3)
        a.axvline(RELEASE_AT, color="0.5", ls=":")
    fig.suptitle("Engine braking through converter reverse flow (thesis Figs. 3.38-3.40)")
    files = [ctx.save_figure(fig, "engine_braking.png")]
    coast = gear_res.t > RELEASE_AT + 1.0
    summary = {
        "min_flow_during_coast_m3_s": float(np.min(gear_res["converter.Q"][coast])),
        "speed_end_in_gear_kmh": float(m_s_to_kmh(gear_res["vehicle.v"][-1])),
        "speed_end_neutral_kmh": float(m_s_to_kmh(neutral_res["vehicle.v"][-1])),
        "engine_rpm_end_in_gear": float(rad_s_to_rpm(gear_res["engine.w"][-1])),
        "engine_rpm_end_neutral": float(rad_s_to_rpm(neutral_res["engine.w"][-1])),
    }
    files.append(ctx.save_json(summary, "summary.json"))
    ctx.progress(f"engine braking: flow down to {summary['min_flow_during_coast_m3_s']:.4f} m³/s")
    return StudyOutput(tuple(files), summary)


STUDY = Study(
    name="engine-braking",
    title="Engine braking through converter reverse flow, compared with neutral",
    reproduces="thesis Figs. 3.38-3.40",
    run=_run,
)
