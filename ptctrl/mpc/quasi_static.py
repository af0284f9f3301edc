"""Quasi-static (backward-facing) powertrain model for gear-sequence optimisation.

Derived from the same components and parameters as :func:`ptctrl.powertrain.build_powertrain`;
only the dynamics are dropped. Given the vehicle speed ``v`` and acceleration ``a`` of a
drive cycle, the model walks backwards from the road to the crank:

1. **Road load** (the plant's :class:`~ptctrl.plant.driveline.RoadLoad`): ``F = m a + c_r
   m g cos α tanh(v/v_r) + ½ c_d ρ A |v| v + m g sin α`` (still air, ``|v|`` not smoothed);
   the wheel torque adds the wheel inertia,
   ``T_w = F r + J_w a / r`` (the tire's slip, < 0.2 % in traction, is neglected).
2. **Final drive and gearbox** (Table 3.3): ``T_in = T_out / (i η)`` while power flows
   forward and ``T_in = η T_out / i`` in overrun, as in the plant's
   :class:`~ptctrl.plant.driveline.AutomaticGearbox` and
   :class:`~ptctrl.plant.library.IdealGear`; the output shaft and the turbine inertia
   add ``J ω̇``.
3. **Converter**: locked — the engine turns with the turbine; open — the steady
   characteristic of the plant's own converter
   (:mod:`ptctrl.powertrain.converter_steady_state`: pump and turbine torque per pump
   speed squared, ``c_p(SR)``, ``c_t(SR)``, drive and overrun branches, bridged linearly
   through 0 at ``SR = 1`` across the band where no unique steady state exists) gives the
   pump speed that transmits the turbine torque (vectorised bisection; ``τ_t`` is monotonic
   in the pump speed). The engine-side inertia (crank and pump) is accelerated with the
   turbine's angular acceleration, exact when locked and an approximation when open.
4. **Engine** (:class:`EngineMap`): the mean-value engine's steady state is tabulated once
   over speed × throttle by :class:`~ptctrl.linearize.TrimProblem` (batched over speeds,
   continued along the throttle, spark at MBT by fixed-point iteration, Φ and EGR from the
   baseline's :class:`~ptctrl.controllers.EngineCalibration`, idle bypass closed) and
   resampled onto speed × normalised torque; fuel rate and throttle are interpolated
   bilinearly. Below the closed-throttle torque the engine runs at closed throttle and
   the brake takes the rest; an engine that the load would pull below idle is held at
   idle by the idle controller (its bypass air is the same air as a slightly open
   throttle, so the map's fuel at idle speed and that torque is exact in steady state).

An operating point is **infeasible** where the engine speed leaves ``[idle, limiter]``
(locked converter: below the gear's least locked speed of the drivability constraint set,
:class:`~ptctrl.controllers.drivability.DrivabilityConstraints`), or the torque exceeds the
full-load torque less a reserve. How far a point asks beyond what the car can give — the
relative torque excess over that limit plus the relative speed excess over the limiter —
is its ``shortfall``: the planners saturate on it when a trace asks too much
(:func:`ptctrl.mpc.dp.stage_costs`). What the reduction leaves out — manifold filling,
converter and shaft dynamics, the inertia phase of a shift, the driver's tracking error —
is measured by replaying a gear sequence on the nonlinear plant (:mod:`ptctrl.mpc.dp`).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ptctrl.controllers import EngineCalibration
from ptctrl.controllers.drivability import DrivabilityConstraints
from ptctrl.errors import OperatingPointError
from ptctrl.mpc.control_model import gear_parameters
from ptctrl.plant.driveline import RoadLoad
from ptctrl.powertrain.builder import default_parameters, powertrain_value
from ptctrl.powertrain.converter_steady_state import trim_batch
from ptctrl.units import rpm_to_rad_s

__all__ = [
    "N_GEARS",
    "ConverterMap",
    "EngineMap",
    "OperatingPoints",
    "QuasiStaticPowertrain",
    "cached_model",
    "converter_map",
    "engine_map",
]

#: Forward gears of the automatic gearbox.
N_GEARS = 4
#: rad/s per rpm (one factor for a whole speed grid)
_RPM = rpm_to_rad_s(1.0)
#: Bracket of the pump-speed bisection [rad/s] (far above any feasible engine speed).
_W_HIGH = 1500.0
#: Bisection steps: the bracket over 2²⁶, 2·10⁻⁵ rad/s, far below what the maps resolve.
_BISECTIONS = 26


# -- engine ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class EngineMap:
    """Steady-state map of the mean-value engine, interpolated on speed × normalised torque.

    Attributes
    ----------
    speed
        (nw,) uniform engine-speed grid [rad/s].
    throttle_grid
        (nu,) throttle positions of the tabulation [1].
    torque
        (nw, nu) brake torque [N·m] at each speed and throttle.
    fuel
        (nw, nu) fuel rate [kg/s].
    s_grid
        (ns,) uniform normalised-torque grid ``s = (T − T_min)/(T_max − T_min)`` [1].
    fuel_s, throttle_s
        (nw, ns) fuel rate [kg/s] and throttle [1] resampled on ``s``.
    """

    speed: np.ndarray
    throttle_grid: np.ndarray
    torque: np.ndarray
    fuel: np.ndarray
    s_grid: np.ndarray = field(repr=False)
    fuel_s: np.ndarray = field(repr=False)
    throttle_s: np.ndarray = field(repr=False)

    @classmethod
    def from_table(
        cls,
        speed: np.ndarray,
        throttle: np.ndarray,
        torque: np.ndarray,
        fuel: np.ndarray,
        n_torque: int = 81,
    ) -> EngineMap:
        """Build from a speed × throttle table (torque increasing along the throttle)."""
        speed, throttle = np.asarray(speed, float), np.asarray(throttle, float)
        torque, fuel = np.asarray(torque, float), np.asarray(fuel, float)
        s = np.linspace(0.0, 1.0, n_torque)
        fuel_s = np.empty((speed.size, n_torque))
        thr_s = np.empty_like(fuel_s)
        for i in range(speed.size):
            # a plateau (wide-open throttle at low speed) must stay strictly increasing
            row = np.maximum.accumulate(torque[i]) + 1e-9 * np.arange(throttle.size)
            t_query = row[0] + s * (row[-1] - row[0])
            fuel_s[i] = np.interp(t_query, row, fuel[i])
            thr_s[i] = np.interp(t_query, row, throttle)
        return cls(speed, throttle, torque, fuel, s, fuel_s, thr_s)

    @property
    def torque_min(self) -> np.ndarray:
        """(nw,) closed-throttle torque [N·m] at the grid speeds."""
        return self.torque[:, 0]

    @property
    def torque_max(self) -> np.ndarray:
        """(nw,) full-load torque [N·m] at the grid speeds."""
        return np.max(self.torque, axis=1)

    def _speed_index(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dw = self.speed[1] - self.speed[0]
        x = np.clip((np.asarray(w, float) - self.speed[0]) / dw, 0.0, self.speed.size - 1.0)
        i = np.minimum(x.astype(int), self.speed.size - 2)
        return i, x - i

    def torque_limits(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closed-throttle and full-load torque [N·m] at engine speed ``w`` [rad/s]
        (speeds outside the grid are clamped to it)."""
        i, f = self._speed_index(w)
        lo, hi = self.torque_min, self.torque_max
        return lo[i] * (1 - f) + lo[i + 1] * f, hi[i] * (1 - f) + hi[i + 1] * f

    def _lookup(self, table: np.ndarray, w: np.ndarray, torque: np.ndarray) -> np.ndarray:
        i, f = self._speed_index(w)
        lo, hi = self.torque_limits(w)
        s = np.clip((np.asarray(torque, float) - lo) / np.maximum(hi - lo, 1e-9), 0.0, 1.0)
        x = s * (self.s_grid.size - 1)
        j = np.minimum(x.astype(int), self.s_grid.size - 2)
        g = x - j
        return (
            table[i, j] * (1 - f) * (1 - g)
            + table[i + 1, j] * f * (1 - g)
            + table[i, j + 1] * (1 - f) * g
            + table[i + 1, j + 1] * f * g
        )

    def fuel_rate(self, w: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Steady fuel rate [kg/s] at speed ``w`` [rad/s] and brake torque [N·m] (the
        torque clamped to the engine's range)."""
        return self._lookup(self.fuel_s, w, torque)

    def throttle(self, w: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Steady throttle [1] that gives ``torque`` [N·m] at speed ``w`` [rad/s]."""
        return self._lookup(self.throttle_s, w, torque)


def _engine_trim(params: Mapping[str, float]):
    """Engine on a torque dynamometer, its trim problem (speed and throttle held, load
    torque free) and the numeric parameter vector."""
    from ptctrl.linearize import TrimProblem
    from ptctrl.plant import PlantBuilder
    from ptctrl.plant.engine import MeanValueEngine
    from ptctrl.plant.library import TorqueSource

    b = PlantBuilder()
    engine = b.add(MeanValueEngine("engine", idle_control=False))
    load = b.add(TorqueSource("load"))
    b.connect(engine.flange, load.flange)
    plant = b.build()
    known = set(plant.parameter_names)
    values = {k: float(v) for k, v in params.items() if k in known}
    values["engine.bypass_area"] = 0.0  # above idle the idle controller keeps it closed
    fix = ["engine.w", "engine.throttle", "engine.spark_advance", "engine.phi", "engine.egr_area"]
    trim = TrimProblem(plant, fix=fix, free=["load.tau"])
    return plant, trim, plant.parameter_vector(values)


def engine_map(
    params: Mapping[str, float] | None = None,
    *,
    speeds_rpm: np.ndarray | None = None,
    throttles: np.ndarray | None = None,
    calibration: EngineCalibration | None = None,
    tol: float = 1e-5,
) -> EngineMap:
    """Tabulate the mean-value engine's steady state (see the module docstring).

    Parameters
    ----------
    params
        Parameter values by path (default :func:`ptctrl.powertrain.default_parameters`).
    speeds_rpm
        Uniform speed grid [rpm] (default 600…6300 rpm, 39 points).
    throttles
        Increasing throttle grid [1] from 0 to 1 (default quadratic spacing, dense where
        the torque rises fastest, plus both sides of the full-load enrichment step).
    calibration
        Spark offset from MBT, Φ and EGR of the ECU (default the baseline's).
    tol
        Largest admissible steady-state residual (Pa/s, K/s and rad/s² scaled).

    Raises
    ------
    OperatingPointError
        A point without a steady state.
    """
    cal = calibration or EngineCalibration()
    values = dict(default_parameters(overrides=dict(params or {})))
    rpm = np.linspace(600.0, 6300.0, 39) if speeds_rpm is None else np.asarray(speeds_rpm, float)
    if throttles is None:
        step = cal.full_load_throttle
        throttles = np.unique(np.r_[np.linspace(0.0, 1.0, 57) ** 2, step, step + 1e-3])
    thr = np.asarray(throttles, float)
    _, trim, p = _engine_trim(values)
    dae = trim.dae
    nw, nu = rpm.size, thr.size
    w = rpm * _RPM
    P = np.repeat(p[:, None], nw, axis=1)
    signals = dae.signals.map(nw)
    unpack = trim.unpack.map(nw)
    start = {"engine.p_m": 2.0e4, "engine.T_m": 293.0, "engine.p_exh": 1.02e5}
    guess = np.repeat(
        np.array([start.get(n, 0.0) for n in trim.unknown_names])[:, None], nw, axis=1
    )
    order = [*trim.x_fix, *trim.u_fix]
    torque, fuel = np.empty((nw, nu)), np.empty((nw, nu))
    spark = np.full(nw, 0.5)
    i_T, i_F, i_S = (
        dae.signal_names.index(n)
        for n in ("engine.torque_brake", "engine.fuel_rate", "engine.spark_mbt")
    )
    for j, u in enumerate(thr):
        phi = cal.phi_full_load if u > cal.full_load_throttle else cal.phi
        for _ in range(4):  # spark at MBT: MBT depends on the manifold pressure
            held_values = {
                "engine.w": w,
                "engine.throttle": np.full(nw, u),
                "engine.spark_advance": spark,
                "engine.phi": np.full(nw, phi),
                "engine.egr_area": np.full(nw, cal.egr_area),
            }
            held = np.array([held_values[n] for n in order])
            sol, res = trim.solve_batch(held, P, guess)
            x, z, uu = unpack(sol, held)
            sig = np.array(signals(x, z, uu, P))
            spark = sig[i_S] + cal.spark_offset
            guess = sol
        bad = ~(res < tol)
        if np.any(bad):
            raise OperatingPointError(
                f"engine map: no steady state at throttle {u:.4g}, speeds "
                f"{np.round(rpm[bad]).tolist()} rpm (residual {np.nanmax(res):.3g})"
            )
        torque[:, j], fuel[:, j] = sig[i_T], sig[i_F]
    return EngineMap.from_table(w, thr, torque, fuel)


# -- converter ------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ConverterMap:
    """Steady converter torques per pump speed squared, by speed ratio.

    Attributes
    ----------
    speed_ratio
        (n,) increasing ``SR = w_t/w_p`` [1], including ``SR = 1`` (no torque).
    c_pump
        (n,) ``τ_p / w_p²``: torque the pump takes from the engine [N·m·s²/rad²]
        (negative in overrun).
    c_turbine
        (n,) ``τ_t / w_p²``: torque the turbine delivers to the gearbox [N·m·s²/rad²].
    """

    speed_ratio: np.ndarray
    c_pump: np.ndarray
    c_turbine: np.ndarray

    def torques(
        self, w_p: np.ndarray | float, w_t: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(τ_p, τ_t)`` [N·m] at pump and turbine speeds [rad/s] (``w_p > 0``)."""
        w_p = np.maximum(np.asarray(w_p, float), 1e-6)
        sr = np.clip(np.asarray(w_t, float) / w_p, 0.0, self.speed_ratio[-1])
        w2 = w_p**2
        return (
            np.interp(sr, self.speed_ratio, self.c_pump) * w2,
            np.interp(sr, self.speed_ratio, self.c_turbine) * w2,
        )

    @property
    def min_pump_speed_ratio(self) -> float:
        """Smallest ``w_p/w_t`` the table covers (deepest overrun)."""
        return 1.0 / float(self.speed_ratio[-1])


def converter_map(params: Mapping[str, float] | None = None, *, w_p: float = 200.0) -> ConverterMap:
    """Tabulate the converter's steady characteristic (drive and overrun) from the plant.

    Parameters
    ----------
    params
        Parameter values by path (only ``converter.*`` are used).
    w_p
        Pump speed of the tabulation [rad/s] (the model's torques scale with ``w_p²``).
    """
    conv = {k: float(v) for k, v in (params or {}).items() if k.startswith("converter.")}
    sr = np.concatenate([np.linspace(0.0, 0.97, 98), np.linspace(1.025, 3.5, 100)])
    batch = trim_batch()
    p = batch.parameter_vector(conv)
    states = batch.solve(sr, np.full(sr.size, w_p), np.repeat(p[:, None], sr.size, axis=1))
    if not np.all(states.ok):
        bad = np.round(sr[~states.ok], 4).tolist()
        raise OperatingPointError(f"converter map: no unique steady state at speed ratios {bad}")
    c_p = states.values["tau_p"] / w_p**2
    c_t = -states.values["tau_t"] / w_p**2
    keep = states.speed_ratio < 1.0
    return ConverterMap(
        np.r_[states.speed_ratio[keep], 1.0, states.speed_ratio[~keep]],
        np.r_[c_p[keep], 0.0, c_p[~keep]],
        np.r_[c_t[keep], 0.0, c_t[~keep]],
    )


# -- powertrain -----------------------------------------------------------------------------
@dataclass(frozen=True)
class OperatingPoints:
    """Quasi-static operating points (arrays of one broadcast shape).

    Attributes
    ----------
    engine_speed, turbine_speed
        [rad/s].
    engine_torque
        Brake torque of the engine [N·m].
    throttle
        Steady throttle [1] (at idle: the opening that admits the idle controller's air).
    fuel_rate
        [kg/s]; ``inf`` where infeasible.
    brake_torque
        Torque the brake must add at the wheel [N·m] (≥ 0 means braking).
    feasible
        Engine speed within limits and torque within the full-load curve.
    shortfall
        How far the point asks beyond the car [1]: the engine torque's relative excess over
        the full-load torque less the reserve plus the engine speed's relative excess over
        the limiter (0 where both are within; ``inf`` where the point is excluded by a rule
        rather than by the car's limits: a locked converter below the gear's floor).
    """

    engine_speed: np.ndarray
    turbine_speed: np.ndarray
    engine_torque: np.ndarray
    throttle: np.ndarray
    fuel_rate: np.ndarray
    brake_torque: np.ndarray
    feasible: np.ndarray
    shortfall: np.ndarray


class QuasiStaticPowertrain:
    """Backward-facing powertrain (module docstring) with the sedan's parameters.

    Parameters
    ----------
    params
        Parameter values by path (defaults merged with these overrides).
    engine, converter
        Pre-computed maps (default: tabulated from ``params``).
    calibration
        ECU settings used for the engine map.
    torque_reserve
        Fraction of the full-load torque kept in reserve for the driver's corrections
        (points above ``(1 − reserve)·T_max`` are infeasible) [1].
    constraints
        Drivability constraint set (default:
        :meth:`~ptctrl.controllers.drivability.DrivabilityConstraints.from_parameters` of
        ``params``): its least locked-converter engine speed per gear bounds the locked
        operating points.

    Attributes
    ----------
    lockup_min_speed
        ``(4,)`` least engine speed with the lock-up clutch engaged, gears 1–4 [rad/s]
        (``constraints.w_locked_min``).
    """

    def __init__(
        self,
        params: Mapping[str, float] | None = None,
        *,
        engine: EngineMap | None = None,
        converter: ConverterMap | None = None,
        calibration: EngineCalibration | None = None,
        torque_reserve: float = 0.05,
        constraints: DrivabilityConstraints | None = None,
    ) -> None:
        p = dict(default_parameters(overrides=dict(params or {})))
        self.params = p
        self.engine = engine or engine_map(p, calibration=calibration)
        self.converter = converter or converter_map(p)
        gears = [gear_parameters(p, g) for g in range(1, N_GEARS + 1)]
        self.gear_ratio = np.array([r for r, _ in gears])
        self.gear_efficiency = np.array([e for _, e in gears])
        self.final_ratio = powertrain_value(p, "final_drive.ratio")
        self.final_eff = (
            powertrain_value(p, "final_drive.efficiency_forward"),
            powertrain_value(p, "final_drive.efficiency_reverse"),
        )
        self.r = powertrain_value(p, "tire.r")
        #: the plant's road load (its aerodynamic drag taken without the smoothing of |v|)
        self.road = RoadLoad.from_parameters(p)
        self.mass = self.road.m
        self.J_wheel = powertrain_value(p, "wheel.J")
        self.J_output = powertrain_value(p, "output_shaft.J")
        self.J_turbine = powertrain_value(p, "converter.I_t")
        self.J_engine = powertrain_value(p, "engine.J") + powertrain_value(p, "converter.I_p")
        self.w_idle = powertrain_value(p, "engine.w_idle")
        self.w_max = powertrain_value(p, "engine.w_limit") - 3 * powertrain_value(
            p, "engine.dw_limit"
        )
        self.torque_reserve = float(torque_reserve)
        self.constraints = constraints or DrivabilityConstraints.from_parameters(p)
        self.lockup_min_speed = np.asarray(self.constraints.w_locked_min, float)

    # ---------------------------------------------------------------------------------
    def turbine_speed(self, v: np.ndarray, gear: np.ndarray | int) -> np.ndarray:
        """Turbine (gearbox input) speed [rad/s] at vehicle speed ``v`` [m/s] in ``gear``."""
        return (
            np.asarray(v, float) / self.r * self.final_ratio * self.gear_ratio[np.asarray(gear) - 1]
        )

    def wheel_torque(
        self, v: np.ndarray, a: np.ndarray, grade: float | np.ndarray = 0.0
    ) -> np.ndarray:
        """Torque the drive shaft must deliver to the wheel [N·m]."""
        v, a = np.asarray(v, float), np.asarray(a, float)
        grade = np.asarray(grade, float)
        road = self.road
        force = (
            self.mass * a
            + road.rolling(v, grade)
            + road.aerodynamic(v, smoothing=0.0)
            + road.gravity(grade)
        )
        return force * self.r + self.J_wheel * a / self.r

    @staticmethod
    def _through(t_out: np.ndarray, ratio: np.ndarray | float, eff: tuple) -> np.ndarray:
        """Input torque of a gear stage for output torque ``t_out``, the efficiency acting
        in the direction of power flow."""
        fwd, rev = eff
        return np.where(t_out >= 0.0, t_out / (ratio * fwd), t_out * rev / ratio)

    def operating_points(
        self,
        v: np.ndarray,
        a: np.ndarray,
        gear: np.ndarray,
        locked: np.ndarray,
        grade: float | np.ndarray = 0.0,
    ) -> OperatingPoints:
        """Quasi-static operating points (all arguments broadcast together).

        Parameters
        ----------
        v, a
            Vehicle speed [m/s] and acceleration [m/s²].
        gear
            Gear 1…4.
        locked
            Lock-up clutch engaged (bool).
        grade
            Road grade [rad].
        """
        v, a, gear, locked = np.broadcast_arrays(
            np.asarray(v, float),
            np.asarray(a, float),
            np.asarray(gear, int),
            np.asarray(locked, bool),
        )
        ratio = self.gear_ratio[gear - 1]
        eta = self.gear_efficiency[gear - 1]
        t_w = self.wheel_torque(v, a, grade)
        dw_out = a / self.r * self.final_ratio  # gearbox output acceleration [rad/s²]
        t_fd = self._through(t_w, self.final_ratio, self.final_eff) + self.J_output * dw_out
        t_gb = np.where(t_fd >= 0.0, t_fd / (ratio * eta), t_fd * eta / ratio)
        w_t = self.turbine_speed(v, gear)
        dw_t = dw_out * ratio
        tau_t = t_gb + self.J_turbine * dw_t  # torque the turbine must deliver
        inertia = self.J_engine * dw_t
        eng = self.engine
        # locked: engine on the turbine
        w_lock = w_t
        # open: pump speed for the turbine torque, and the closed-throttle (or idle) speed
        # (the bisection only where the converter is open: half the work of a stage table)
        w_req, w_closed = np.array(w_t, float), np.array(w_t, float)
        open_ = ~locked
        if np.any(open_):
            w_req[open_], w_closed[open_] = self._open_speeds(
                w_req[open_], np.asarray(tau_t)[open_], np.asarray(inertia)[open_]
            )
        w_open = np.maximum(w_req, w_closed)
        w_e = np.where(locked, w_lock, w_open)
        tau_p_open, tau_t_open = self.converter.torques(w_open, w_t)
        t_e = np.where(locked, tau_t, tau_p_open) + inertia
        t_min, t_max = eng.torque_limits(w_e)
        t_fuel = np.clip(t_e, t_min, t_max)  # beyond full load: what the engine gives
        surplus = np.where(
            locked, np.maximum(t_fuel - t_e, 0.0), np.maximum(tau_t_open - tau_t, 0.0)
        )
        # surplus torque at the turbine → brake torque at the wheel
        brake = np.where(
            locked | (w_open > w_req),
            surplus * ratio * self.final_ratio,
            0.0,
        )
        w_min = np.where(locked, self.lockup_min_speed[gear - 1], self.w_idle * 0.999)
        t_avail = (1 - self.torque_reserve) * t_max
        excluded = w_e < w_min  # a rule (floor), not a limit of the car: never saturated
        shortfall = np.maximum(t_e / np.maximum(t_avail, 1e-9) - 1.0, 0.0) + np.maximum(
            w_e / self.w_max - 1.0, 0.0
        )
        shortfall = np.where(excluded, np.inf, shortfall)
        feasible = shortfall == 0.0
        fuel = np.where(feasible, eng.fuel_rate(w_e, t_fuel), np.inf)
        return OperatingPoints(
            engine_speed=w_e,
            turbine_speed=w_t,
            engine_torque=t_fuel,
            throttle=eng.throttle(w_e, t_fuel),
            fuel_rate=fuel,
            brake_torque=brake,
            feasible=feasible,
            shortfall=shortfall,
        )

    def _open_speeds(
        self, w_t: np.ndarray, tau_t: np.ndarray, inertia: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pump speed transmitting ``tau_t``, and the speed where the closed-throttle
        engine balances the pump (at least idle), by joint bisection [rad/s]."""
        conv, eng = self.converter, self.engine
        w_t, tau_t, inertia = (np.asarray(a, float).ravel() for a in (w_t, tau_t, inertia))
        n = w_t.size
        # both bisections in one array (first half: the turbine torque, second: the pump
        # against the closed-throttle engine), both converter tables in one lookup (the
        # pump's shifted past the turbine's speed ratios): the planner's hot loop, where
        # numpy's per-call cost, not the arithmetic, sets the time
        sr_max = float(conv.speed_ratio[-1])
        offset = sr_max + 1.0
        xp = np.r_[conv.speed_ratio, conv.speed_ratio + offset]
        fp = np.r_[conv.c_turbine, conv.c_pump]
        w2 = np.r_[w_t, w_t]
        shift = np.r_[np.zeros(n), np.full(n, offset)]
        target = np.r_[tau_t, np.zeros(n)]
        lo = np.r_[w_t, w_t] * conv.min_pump_speed_ratio
        hi = np.full(2 * n, _W_HIGH)
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            ratio = np.clip(w2 / np.maximum(mid, 1e-6), 0.0, sr_max)
            value = np.interp(ratio + shift, xp, fp) * mid**2
            value[n:] += inertia
            target[n:] = np.interp(mid[n:], eng.speed, eng.torque_min)
            up = value < target
            lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
        lo_a, hi_a, lo_b, hi_b = lo[:n], hi[:n], lo[n:], hi[n:]
        return 0.5 * (lo_a + hi_a), np.maximum(0.5 * (lo_b + hi_b), self.w_idle)

    # ---------------------------------------------------------------------------------
    def stage_table(
        self, speeds: np.ndarray, dt: float = 1.0, grade: float | np.ndarray = 0.0
    ) -> OperatingPoints:
        """Operating points of every step of a speed trace, for every gear and lock-up.

        Step ``k`` runs from ``speeds[k]`` to ``speeds[k+1]`` (``dt`` apart), evaluated at
        its mid speed and constant acceleration. Arrays have shape ``(n − 1, 4, 2)``:
        step, gear − 1, lock-up (0 open, 1 engaged).
        """
        v = np.asarray(speeds, float)
        return self.step_table(v[:-1], v[1:], dt, grade)

    def step_table(
        self,
        v_start: np.ndarray,
        v_end: np.ndarray,
        dt: float = 1.0,
        grade: float | np.ndarray = 0.0,
    ) -> OperatingPoints:
        """Operating points of steps from ``v_start`` to ``v_end`` [m/s] (``(n,)`` each,
        ``dt`` long), for every gear and lock-up: shape ``(n, 4, 2)`` as
        :meth:`stage_table` (which is this on consecutive speeds)."""
        v0, v1 = np.asarray(v_start, float), np.asarray(v_end, float)
        v_mid = 0.5 * (v0 + v1)[:, None, None]
        acc = ((v1 - v0) / dt)[:, None, None]
        gear = np.arange(1, N_GEARS + 1)[None, :, None]
        locked = np.array([False, True])[None, None, :]
        return self.operating_points(v_mid, acc, gear, locked, grade)


def cached_model(
    params: Mapping[str, float] | None = None, *, torque_reserve: float = 0.05
) -> QuasiStaticPowertrain:
    """A :class:`QuasiStaticPowertrain` for these parameter values, built once per process.

    Tabulating the engine and converter maps takes a few seconds; controllers built
    repeatedly for the same parameters (a study's runs, the registry factories) share
    one model, which is never modified after construction.

    Parameters
    ----------
    params
        Parameter values by path (defaults merged with these overrides).
    torque_reserve
        Fraction of the full-load torque kept in reserve [1].
    """
    key = tuple(sorted((str(k), float(v)) for k, v in dict(params or {}).items()))
    return _cached_model(key, float(torque_reserve))


@functools.lru_cache(maxsize=4)
def _cached_model(
    key: tuple[tuple[str, float], ...], torque_reserve: float
) -> QuasiStaticPowertrain:
    return QuasiStaticPowertrain(dict(key), torque_reserve=torque_reserve)
