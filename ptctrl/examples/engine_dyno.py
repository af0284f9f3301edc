"""PMDC dynamometer holding the crank-angle engine at constant speed (thesis §4.1.7).

The bench of Figs. 4.12, 4.17 and 4.27–4.30::

    engine (MultiCycleEngine) ─ shaft (torque sensor) ─ dyno (PMDC, current drive)
                              └ speed (sensor) → speed_pid → dyno.i_cmd

The dynamometer is :class:`~ptctrl.plant.library.dynamometer.Dynamometer` with its
defaults (:data:`DYNAMOMETER`): the PID acts on the speed error ``e = n_ref − n`` in rad/s
with the thesis's structure ``i = K_P(e + (1/t_I)∫e + t_D ė)`` (eq. 4.46) and gains
``K_P = 50 A/(rad/s)``, ``t_I = 1 s``, ``t_D = 5 s`` (so ``kp = 50``, ``ki = 50``,
``kd = 250``) through a derivative filter of 50 ms; the machine's torque ``k·i`` (4.48)
with ``k = 1 N·m/A`` and armature inertia and damping (4.47). The derivative term acts
below the filter frequency as a large virtual inertia, which is what keeps the speed within
a fraction of an rpm against the engine's firing pulses. The fast path's load is the same
record, built from the bench's parameter values.

The start is bumpless: a short run of the fast path
(:class:`~ptctrl.plant.engine.cylinder.cycle_sim.CycleResolvedEngine`) at the same
operating point gives the manifold state and the dynamometer current, which set the
plant's initial state and the PID integral.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ptctrl.examples.rigs import Example
from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.engine.multicycle import MultiCycleEngine
from ptctrl.plant.library import TorqueSensor
from ptctrl.plant.library.dynamometer import Dynamometer
from ptctrl.sim import SimulationResult, SolverOptions, simulate
from ptctrl.units import pa_to_bar, rpm_to_rad_s

__all__ = [
    "DEFAULT_PARAMS",
    "DYNAMOMETER",
    "EngineDynoExample",
    "build_engine_dyno",
    "dyno_summary",
    "engine_dyno",
]

_RPM = rpm_to_rad_s(1.0)  # rad/s per rpm: w_ref = rpm * _RPM
#: The bench's dynamometer (thesis §4.1.7).
DYNAMOMETER = Dynamometer()
#: Dynamometer and controller parameters (the engine keeps its defaults, which are those
#: of ``sedan_engine_multicycle.toml``).
DEFAULT_PARAMS: dict[str, float] = {
    **DYNAMOMETER.machine_parameters("dyno"),
    **DYNAMOMETER.controller_parameters("speed_pid"),
}


@dataclass(frozen=True)
class EngineDynoExample(Example):
    """An :class:`~ptctrl.examples.rigs.Example` with the run's settings.

    Attributes
    ----------
    w_ref
        Reference speed [rad/s].
    options
        Solver settings of :meth:`simulate`.
    start
        The fast path's steady state used for the start (manifold, current).
    """

    w_ref: float = rpm_to_rad_s(3000)
    options: SolverOptions = field(default_factory=SolverOptions)
    start: dict[str, float] = field(default_factory=dict)

    def simulate(self, dt: float = 5e-4) -> SimulationResult:
        """Run the bench with output interval ``dt`` [s]."""
        return simulate(
            self.plant,
            self.params,
            self.inputs,
            self.t_final,
            x0=self.x0,
            dt=dt,
            options=self.options,
        )


def build_engine_dyno(*, w_start: float, emissions: bool = False, **engine: Any) -> Plant:
    """The bench plant. Inputs: ``speed_pid.reference`` [rad/s] and the engine's
    ``throttle``, ``spark_advance``, ``phi``, ``egr_area``."""
    b = PlantBuilder()
    eng = b.add(
        MultiCycleEngine(
            "engine", idle_control=False, emissions=emissions, w_start=w_start, **engine
        )
    )
    shaft = b.add(TorqueSensor("shaft"))
    b.connect(eng.flange, shaft.flange_a)
    DYNAMOMETER.add_speed_controlled(b, shaft.flange_b, eng.flange, w_start=w_start)
    return b.build()


def engine_dyno(
    *,
    rpm: float = 3000.0,
    throttle: float = 1.0,
    spark_advance: float | None = None,
    phi: float = 1.0,
    t_final: float = 0.5,
    params: Mapping[str, float] | None = None,
    options: SolverOptions | None = None,
) -> EngineDynoExample:
    """The bench at ``rpm`` with the engine at ``throttle`` (1 = WOT).

    Parameters
    ----------
    rpm
        Reference speed [rpm].
    throttle, phi
        Engine inputs [1].
    spark_advance
        Spark advance [rad]; default the engine's MBT law at the operating point.
    t_final
        End time [s].
    params
        Overrides of :data:`DEFAULT_PARAMS` and engine parameters (``"engine.<name>"``).
    options
        Solver settings (default rtol 1e-5, JIT-compiled).
    """
    from ptctrl.plant.engine.cylinder.cycle_sim import CycleResolvedEngine

    w_ref = rpm * _RPM
    values = {**DEFAULT_PARAMS, **dict(params or {})}
    engine_params = {k: v for k, v in values.items() if k.startswith("engine.")}
    fast = CycleResolvedEngine(engine_params, jit=False)
    v = fast.values
    if spark_advance is None:
        spark_advance = v["spark_mbt_0"] + v["spark_mbt_w"] * w_ref
    load = Dynamometer.from_parameters(values, machine="dyno", controller="speed_pid", w_ref=w_ref)
    warm = fast.simulate(0.2, throttle=throttle, spark_advance=spark_advance, phi=phi, load=load)
    last = slice(-60 * 4, None)  # the last engine cycle
    current = float(np.mean(warm["torque_load"][last]) + load.d * w_ref) / load.k
    start = {
        "p_m": float(np.mean(warm["p_m"][last])),
        "T_m": float(np.mean(warm["T_m"][last])),
        "p_exh": float(np.mean(warm["p_exh"][last])),
        "current": current,
        "brake_torque": float(np.mean(warm["torque_brake"][last])),
    }
    plant = build_engine_dyno(
        w_start=w_ref,
        p_m_start=start["p_m"],
        T_m_start=start["T_m"],
        p_exh_start=start["p_exh"],
        spark_start=spark_advance,
        phi_start=phi,
    )
    x0 = {
        "speed_pid.integral": current / values["speed_pid.ki"],
        "speed_pid.e_filt": 0.0,
    }
    inputs = {
        "speed_pid.reference": w_ref,
        "engine.throttle": throttle,
        "engine.spark_advance": spark_advance,
        "engine.phi": phi,
        "engine.egr_area": 0.0,
    }
    return EngineDynoExample(
        title=f"PMDC dynamometer holding the four-cylinder engine at {rpm:g} rpm",
        plant=plant,
        params={k: v for k, v in values.items() if not k.startswith("engine.")} | engine_params,
        inputs=inputs,
        t_final=t_final,
        x0=x0,
        plot_signals=("engine.w", "shaft.tau", "engine.cyl1_pressure", "dyno.i"),
        w_ref=w_ref,
        options=options or SolverOptions(rtol=1e-5, atol=1e-7, jit=True),
        start=start,
    )


def dyno_summary(example: EngineDynoExample, res: SimulationResult, t_settle: float = 0.1) -> dict:
    """Key figures after ``t_settle`` [s]: mean speed error [rpm] over whole cycles, speed
    ripple [rpm], shaft torque mean and peak-to-peak [N·m], BMEP [bar], fuel rate [kg/s]."""
    t = res.t
    w = res["engine.w"]
    cycle = 4 * math.pi / example.w_ref
    n = int((t[-1] - t_settle) / cycle)
    sel = (t >= t[-1] - n * cycle) & (t <= t[-1])
    # time averages over whole cycles (trapezoid), so the firing pulses do not bias them
    span = t[sel][-1] - t[sel][0]

    def mean(y: np.ndarray) -> float:
        return float(np.trapezoid(y[sel], t[sel]) / span)

    V_tot = 4 * math.pi / 4 * 0.085**2 * 0.1
    tau = res["shaft.tau"]
    return {
        "w_ref_rpm": example.w_ref / _RPM,
        "mean_speed_rpm": mean(w) / _RPM,
        "mean_speed_error_rpm": (mean(w) - example.w_ref) / _RPM,
        "speed_ripple_rpm": float(np.ptp(w[sel])) / _RPM,
        "shaft_torque_mean_Nm": mean(tau),
        "shaft_torque_p2p_Nm": float(np.ptp(tau[sel])),
        "bmep_bar": pa_to_bar(mean(res["engine.torque_brake"]) * 4 * math.pi / V_tot),
        "fuel_rate_kg_s": mean(res["engine.fuel_rate"]),
        "cycles_averaged": n,
        "t_settle_s": t_settle,
    }
