"""Error of the control-oriented model against the full hybrid plant.

From every sample of a closed-loop run on the plant, the control model is started at the
plant's state (full-state feedback) and driven open loop with the inputs the plant
actually received; its speed, engine speed and fuel are compared with the plant's after
``k`` samples. Windows containing a gear shift or a lock-up change, or a held standstill,
are skipped (the model has one gear per stage and no stick-slip brake).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ptctrl.evaluation.runner import ClosedLoopRun
from ptctrl.mpc.control_model import build_control_model, gear_parameters
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

__all__ = ["ModelError", "compare_with_plant"]


@dataclass(frozen=True)
class ModelError:
    """RMS prediction errors after ``steps`` samples.

    Attributes
    ----------
    steps
        Prediction lengths [samples].
    speed_kmh, engine_rpm
        RMS error of vehicle speed [km/h] and engine speed [rpm] per prediction length.
    fuel_percent
        RMS relative error of the fuel burnt over the window [%] per prediction length.
    windows
        Number of windows compared per prediction length.
    """

    steps: tuple[int, ...]
    speed_kmh: tuple[float, ...]
    engine_rpm: tuple[float, ...]
    fuel_percent: tuple[float, ...]
    windows: tuple[int, ...]

    def to_dict(self) -> dict[str, object]:
        return {
            "steps": list(self.steps),
            "speed_kmh": list(self.speed_kmh),
            "engine_rpm": list(self.engine_rpm),
            "fuel_percent": list(self.fuel_percent),
            "windows": list(self.windows),
        }


def compare_with_plant(
    run: ClosedLoopRun,
    params: Mapping[str, float] | None = None,
    *,
    steps: Sequence[int] = (1, 10, 20),
    substeps: int = 3,
    stride: int = 2,
) -> ModelError:
    """Open-loop prediction errors of the control model along ``run`` (see module doc).

    Parameters
    ----------
    run
        A closed-loop run on the full plant (any controller).
    params
        Plant parameter values (default: the sedan's).
    steps
        Prediction lengths [samples].
    substeps
        Integration steps per sample of the model.
    stride
        Use every ``stride``-th sample as a window start.
    """
    from ptctrl.powertrain import default_parameters

    values = dict(default_parameters(overrides=dict(params or {})))
    res = run.run.result
    t = res.t
    dt = float(np.median(np.diff(t)))
    gears = np.asarray(res.mode("gearbox.gear")).astype(str)
    locked = np.asarray(res.mode("converter.lockup")).astype(str) == "locked"
    phase = np.asarray(res.mode("gearbox.phase")).astype(str)
    u = np.column_stack([res["engine.throttle"], res["brake.command"]])
    grade = res["vehicle.grade"]
    models = {v: build_control_model(values, v) for v in ("open", "locked")}
    steps_f = {v: m.discrete(dt, substeps) for v, m in models.items()}
    kmax = max(steps)
    err: dict[int, list[tuple[float, float, float]]] = {k: [] for k in steps}
    for i in range(0, len(t) - kmax - 1, stride):
        window = slice(i, i + kmax + 1)
        if len(set(gears[window])) > 1 or gears[i] == "N" or len(set(locked[window])) > 1:
            continue
        if np.any(phase[window] != "engaged") or res["vehicle.v"][i] < 0.5:
            continue
        variant = "locked" if locked[i] else "open"
        model, F = models[variant], steps_f[variant]
        ratio, eff = gear_parameters(values, int(gears[i]))
        x = np.array([res[n][i] for n in model.x_names])
        fuel_model, fuel_plant = 0.0, 0.0
        for k in range(1, kmax + 1):
            q = model.stage_parameters(ratio, eff, float(grade[i + k - 1]), res["engine.T_m"][i])
            xn, fuel, y = F(x, u[i + k - 1], q)
            x = np.array(xn).ravel()
            fuel_model += float(fuel)
            j = i + k
            fuel_plant += (
                0.5 * dt * float(res["engine.fuel_rate"][j - 1] + res["engine.fuel_rate"][j])
            )
            if k in err:
                ev = m_s_to_kmh(float(y[4]) - res["vehicle.v"][j])
                ew = rad_s_to_rpm(float(y[1]) - res["engine.w"][j])
                ef = 100 * (fuel_model - fuel_plant) / max(fuel_plant, 1e-9)
                err[k].append((ev, ew, ef))

    def rms(k: int, c: int) -> float:
        a = np.array([e[c] for e in err[k]])
        return float(np.sqrt(np.mean(a**2))) if a.size else float("nan")

    return ModelError(
        tuple(steps),
        tuple(rms(k, 0) for k in steps),
        tuple(rms(k, 1) for k in steps),
        tuple(rms(k, 2) for k in steps),
        tuple(len(err[k]) for k in steps),
    )
