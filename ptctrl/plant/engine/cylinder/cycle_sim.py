"""Fast multi-cycle simulation of the four-cylinder engine: cylinders integrated separately.

The same equations as :class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine` (closed
cycle, crank §4.1.6, manifolds of the mean-value engine), arranged for speed rather than
for an acausal plant. The crank is advanced in windows of 180° crank angle; each window
starts at one cylinder's cycle start (intake TDC, firing order 1-2-4-3), where that
cylinder's inputs, the crank speed (triggered-sampler semantics, eq. 5.1) and its trapped
gas (speed density from the manifold state) are latched and its whole closed cycle
IVC → EVO is computed at once by the JIT-compiled chained function of
:class:`~.closed_cycle.ClosedCycleModel` (phase by phase, switch angles known in
advance). The crank, manifold and dynamometer states are then integrated over the window
in crank angle by a compiled fixed-step RK4 (2° steps, ``mapaccum``) that reads the
cylinder pressures of the two closed cylinders from their 1° tables and the manifold
pressures for the two open ones. Integrating each cylinder on its own (instead of one
stiff ODE whose step the burning cylinder limits) and keeping the NO/CO equilibrium off
CVODES's Newton path (the kinetics pass of :mod:`.burned_kinetics`) is what makes this
path many times faster than real time (``benchmarks/bench_multicycle_engine.py``).

The approximation against the acausal component: each closed cycle sees the speed of its
cycle start (the thesis's constant-speed-per-cycle assumption, §4.1.1) rather than the
actual crank speed, which at 3000 rpm on a dynamometer varies by < 0.5 % within a cycle.
"""

from __future__ import annotations

import functools
import hashlib
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.buffered import BufferedFunction
from ptctrl.cache import cached_jit_function, compiler_available, jit_options
from ptctrl.errors import ParameterError
from ptctrl.plant.engine import gas
from ptctrl.plant.engine.cylinder import crank_window, geometry, thermo
from ptctrl.plant.engine.cylinder.closed_cycle import SCALES, ClosedCycleModel
from ptctrl.plant.library.dynamometer import Dynamometer
from ptctrl.units import deg_to_rad, rad_s_to_rpm, rpm_to_rad_s

__all__ = ["CycleRecord", "CycleResolvedEngine", "MultiCycleResult"]

_ORDER = (1, 2, 4, 3)
_SPARK_ADVANCE = deg_to_rad(25)  # default of simulate()
Signal = float | Callable[[float], float]


@dataclass(frozen=True)
class CycleRecord:
    """One cylinder cycle: what was latched and what it gave (SI; IMEP in Pa)."""

    cylinder: int
    t_start: float
    spark_advance: float
    phi: float
    x_egr: float
    w_cycle: float
    trapped_mass: float
    fuel_mass: float
    imep_gross: float
    p_max: float
    theta_p_max: float
    T_exhaust: float
    no_ppm: float = math.nan
    co_ppm: float = math.nan
    no_mol: float = math.nan
    co_mol: float = math.nan
    pressure: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)


@dataclass
class MultiCycleResult:
    """Trajectories on the 2° step grid and the per-cycle records."""

    t: np.ndarray
    theta: np.ndarray
    signals: dict[str, np.ndarray]
    cycles: list[CycleRecord]
    wall_time_s: float = 0.0
    compile_time_s: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second."""
        return float(self.t[-1] - self.t[0]) / max(self.wall_time_s, 1e-12)

    def cycle_table(self) -> Any:
        """The cycle records as a :class:`pandas.DataFrame` (without the pressure traces)."""
        import pandas as pd

        rows = [{k: v for k, v in vars(c).items() if k != "pressure"} for c in self.cycles]
        return pd.DataFrame(rows)

    @staticmethod
    def pressure_angles() -> np.ndarray:
        """Crank angles of :attr:`CycleRecord.pressure` [rad from firing TDC], IVC → EVO."""
        return crank_window.PSI_GRID.copy()


class CycleResolvedEngine:
    """Fast four-cylinder engine simulation (see the module docstring).

    Parameters
    ----------
    params
        Values of :class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine` parameters by
        name (with or without an ``"engine."`` prefix); the rest take their defaults.
    emissions
        Kinetic NO and CO per cycle.
    burned_gas
        ``"frozen"`` or ``"equilibrium"`` burned-gas properties.
    rtol, atol
        Tolerances of the closed cycles (scaled states; atol default ``rtol/100``).
    jit
        Compile to C (cached on disk).
    single_zone, kinetics_method
        Integrators of the compression/expansion (``"rk4"`` or ``"cvodes"``) and of the
        NO/CO pass (``"sdirk"`` or ``"cvodes"``): the defaults are fast; CVODES everywhere
        at a tight tolerance is the reference of the benchmark.
    points
        Output samples of the closed-cycle phases (see :class:`ClosedCycleModel`).
    """

    def __init__(
        self,
        params: Mapping[str, float] | None = None,
        *,
        emissions: bool = False,
        burned_gas: str = "frozen",
        rtol: float = 3e-4,
        atol: float | None = None,
        jit: bool = True,
        single_zone: str = "rk4",
        kinetics_method: str = "sdirk",
        points: tuple[int, int, int] = (36, 120, 45),
    ) -> None:
        from ptctrl.plant.engine.multicycle import MultiCycleEngine

        decl = MultiCycleEngine.parameter_declarations()
        values = {k: v.required_default() for k, v in decl.items()}
        for key, value in (params or {}).items():
            name = key.removeprefix("engine.")
            if name not in values:
                raise ParameterError(f"unknown engine parameter '{key}'")
            reason = decl[name].check(float(value))
            if reason:
                raise ParameterError(f"engine parameter '{name}': {reason}")
            values[name] = float(value)
        self.values = values
        self.names = tuple(values)
        self.P = np.array([values[n] for n in self.names])
        self.jit = jit and compiler_available()
        names = ClosedCycleModel("wiebe").parameter_names
        base = self._closed_cycle_constants()
        self.model = ClosedCycleModel(
            "wiebe",
            burned_gas=burned_gas,
            emissions=emissions,
            rtol=rtol,
            atol=rtol * 1e-2 if atol is None else atol,
            jit=self.jit,
            points=points,
            fixed=base,
            kinetics_stride=3,
            kinetics_method=kinetics_method,
            single_zone=single_zone,
        )
        self.emissions = emissions
        self.compile_time_s = 0.0
        self._window: ca.Function | None = None
        self._latch: ca.Function | None = None
        self._cc_template = np.array([base.get(n, 0.0) for n in names])
        self._index = {n: i for i, n in enumerate(names)}

    # -- compiled pieces ------------------------------------------------------------------
    def _q(self, P: ca.SX) -> dict[str, ca.SX]:
        return {n: P[i] for i, n in enumerate(self.names)}

    def _closed_cycle_constants(self) -> dict[str, float]:
        """Closed-cycle parameters that are fixed for this engine (folded as constants)."""
        v = self.values
        return {
            "bore": v["bore"],
            "stroke": v["stroke"],
            "rod": v["rod"],
            "compression_ratio": v["compression_ratio"],
            "T_wall": v["T_wall"],
            "p_crankcase": v["p_crankcase"],
            "hohenberg_c": v["hohenberg_c"],
            "hohenberg_offset": v["hohenberg_offset"],
            "lhv": v["LHV"],
            "eps_start": 1e-5,
            "eps_end": 1e-5,
            "wiebe_a": v["wiebe_a"],
            "wiebe_m": v["wiebe_m"],
            "wiebe_duration": v["wiebe_duration"],
            "wiebe_delay": v["wiebe_delay"],
        }

    def _step_function(self) -> ca.Function:
        return crank_window.step_function(self.values)

    def _build_window(self, jit_opts: dict) -> ca.Function:
        return crank_window.build_window(self.values, jit_opts)

    def _latch_function(self) -> ca.Function:
        """``(y, u, P) -> [m_gas, m, x_dil of the charge, T_IVC]`` at a cycle start."""
        Pv = ca.SX.sym("P", len(self.names))
        q = self._q(Pv)
        y, u = ca.SX.sym("y", 8), ca.SX.sym("u", 2)  # u = [phi, x_egr]
        w, p_m, T_m, p_x = y[1], y[2], y[3], y[5]
        eta_v = gas.volumetric_efficiency(
            w,
            p_m,
            p_x,
            q["compression_ratio"],
            q["gamma"],
            (q["eta_v_c0"], q["eta_v_c1"], q["eta_v_c2"]),
        )
        m_gas = eta_v * geometry.displaced_volume(q["bore"], q["stroke"]) * p_m / (q["R_gas"] * T_m)
        m = m_gas * (1 + u[0] * (1 - u[1]) / thermo.AFR_STOICH)
        return ca.Function(
            "latch", [y, u, Pv], [ca.vertcat(m_gas, m, u[1] * m_gas / m, T_m + q["dT_intake"])]
        )

    def _key(self) -> str:
        h = hashlib.sha256(self._step_function().serialize().encode())
        h.update(repr((crank_window.N_STEPS, crank_window.BUILD, ca.__version__)).encode())
        h.update(repr(jit_options("", "")["jit_options"]["flags"]).encode())
        return h.hexdigest()[:32]

    @property
    def window(self) -> ca.Function:
        """The 180° window integrator ``(y0, tables, c) -> (y, records)``
        for this instance's parameter values (folded in as constants)."""
        if self._window is None:
            if self.jit:
                self._window, seconds = cached_jit_function(
                    "crank_window", self._key(), self._build_window
                )
                self.compile_time_s += seconds
            else:
                self._window = self._build_window({})
            self._latch = self._latch_function()
            # latch and closed cycle in one call with one output vector (a CasADi call from
            # Python and each conversion of an output cost tens of microseconds)
            f = self.model.function
            y, u = ca.MX.sym("y", 8), ca.MX.sym("u", 2)  # u = [spark advance, phi]
            latched = self._latch(y, ca.vertcat(u[1], y[4]), self.P)
            i = self._index
            entries = [ca.MX(float(v)) for v in self._cc_template]
            for name, value in (
                ("w", y[1]),
                ("m", latched[1]),
                ("theta_spark", -u[0]),
                ("phi", u[1]),
                ("x_dil", latched[2]),
                ("T_ivc", latched[3]),
                ("p_exhaust", y[5]),
            ):
                entries[i[name]] = value
            outs = f(ca.vertcat(*entries))
            flat = ca.vertcat(latched, *(ca.vec(o) for o in outs))
            self._cc_flat = ca.Function("cc_flat", [y, u], [flat])
            self._cc_shapes = [o.shape for o in outs]
            self._make_layout()
            self._cc_call = BufferedFunction(self._cc_flat)
            self._window_call = BufferedFunction(self._window)
            self.compile_time_s += self.model.compile_time_s
        return self._window

    # -- simulation ---------------------------------------------------------------------
    def _closed_cycle(self, y: np.ndarray, spark: float, phi: float) -> dict[str, Any]:
        """Latch a cylinder at the state ``y`` and run its closed cycle (one CasADi call)."""
        (flat,) = self._cc_call(y, np.array([spark, phi]))
        lay = self._layout
        th0, th1 = flat[lay["angles"]]
        # pressure samples of the three phases (each phase's last sample is the next one's
        # first, before the switch): θ and p on one increasing grid
        theta = np.concatenate(
            (
                -math.pi + lay["tau"][0] * (th0 + math.pi),
                th0 + lay["tau"][1] * (th1 - th0),
                th1 + lay["tau"][2] * (math.pi - th1),
            )
        )
        p = np.concatenate([flat[sl] for sl in lay["p"]]) * SCALES[0]
        j = int(np.argmax(p))
        t_pk, p_pk = _parabola_peak(theta, p, j)
        summary = flat[lay["summary"]]
        rec = {
            "m_gas": float(flat[0]),
            "m": float(flat[1]),
            "x_dil": float(flat[2]),
            "table": np.interp(crank_window.PSI_GRID, theta, p),
            "T_exhaust": summary[lay["T_exhaust"]],
            "p_max": p_pk,
            "theta_p_max": t_pk,
            "W": summary[lay["W"]],
            "m_fuel": summary[lay["m_fuel"]],
        }
        if self.emissions:
            n = flat[lay["n_evo"]] * 1e-6  # µmol -> mol at EVO
            n_b = flat[1] * _burned_moles_per_kg(phi)
            rec |= {
                "no_mol": n[0],
                "co_mol": n[1],
                "no_ppm": 1e6 * n[0] / n_b,
                "co_ppm": 1e6 * n[1] / n_b,
            }
        return rec

    def _make_layout(self) -> None:
        """Slices of the flat closed-cycle output (see :attr:`window`)."""
        pos, offsets = 4, []
        for r, cols in self._cc_shapes:
            offsets.append((pos, r, cols))
            pos += r * cols
        p_slices, taus = [], []
        for k in range(3):
            start, r, cols = offsets[k]
            stop = start + r * cols - (r if k < 2 else 0)  # drop the duplicated end sample
            p_slices.append(slice(start, stop, r))
            n = cols - (1 if k < 2 else 0)
            taus.append(np.linspace(0.0, 1.0, cols)[:n])
        names = self.model.SUMMARY
        lay: dict[str, Any] = {
            "p": p_slices,
            "tau": taus,
            "angles": slice(offsets[3][0], offsets[3][0] + 2),
            "summary": slice(offsets[4][0], offsets[4][0] + len(names)),
        }
        lay |= {n: names.index(n) for n in ("T_exhaust", "W", "m_fuel")}
        if self.emissions:
            start, r, cols = offsets[6]
            lay["n_evo"] = slice(start + r * (cols - 1), start + r * cols)
        self._layout = lay

    def simulate(
        self,
        t_final: float,
        *,
        throttle: Signal = 1.0,
        spark_advance: Signal = _SPARK_ADVANCE,
        phi: Signal = 1.0,
        egr_area: Signal = 0.0,
        load: Dynamometer | None = None,
        w0: float | None = None,
        p_m0: float = 0.95e5,
        T_m0: float = 300.0,
        p_exh0: float = 1.05e5,
        x_egr0: float = 0.0,
    ) -> MultiCycleResult:
        """Run the engine for ``t_final`` seconds (whole 180° windows).

        Parameters
        ----------
        t_final
            End time [s] (the last window ends at or after it).
        throttle, spark_advance, phi, egr_area
            Inputs as for the plant component (1, rad, 1, m²): numbers or functions of
            time, sampled at each window start (spark and Φ are latched per cycle anyway).
        load
            The dynamometer holding the crank, a
            :class:`~ptctrl.plant.library.dynamometer.Dynamometer`; ``None`` keeps the crank at
            ``w0`` (constant speed, no crank dynamics).
        w0, p_m0, T_m0, p_exh0, x_egr0
            Initial speed [rad/s] (default the dyno reference or 3000 rpm) and manifold
            states.
        """
        if not (math.isfinite(t_final) and t_final > 0):
            raise ParameterError(f"t_final must be > 0, got {t_final}")
        _ = self.window  # build or load the compiled functions
        sig = {
            n: (v if callable(v) else (lambda _t, v=v: float(v)))
            for n, v in (
                ("throttle", throttle),
                ("spark", spark_advance),
                ("phi", phi),
                ("egr", egr_area),
            )
        }
        w0 = float(w0 if w0 is not None else (load.w_ref if load else rpm_to_rad_s(3000)))
        if not w0 > 0:
            raise ParameterError(f"initial speed must be > 0 rad/s, got {w0}")
        if load is not None:
            # the crank step is explicit: the dyno's fastest loop (derivative path through its
            # filter) must stay inside RK4's stability region at this speed
            J = self.values["J"] + load.J
            rate = load.k * load.kp * max(load.td / load.filter_time, 1.0) / J
            h = math.pi / crank_window.N_STEPS / w0
            if rate * h > 2.5:
                raise ParameterError(
                    f"dynamometer PID too stiff for the fast path at {rad_s_to_rpm(w0):.0f} rpm "
                    f"(rate {rate:.3g} 1/s × step {h:.2g} s > 2.5): lower t_D or K_P, or "
                    "lengthen the derivative filter"
                )
        wall0 = time.perf_counter()
        y = np.array([0.0, w0, p_m0, T_m0, x_egr0, p_exh0, 0.0, 0.0])
        start = self._closed_cycle(y, sig["spark"](0.0), sig["phi"](0.0))
        hist = {c: start for c in _ORDER}
        if load is not None:  # bumpless start: the integral holds the steady-state current
            V_tot = 4 * geometry.displaced_volume(self.values["bore"], self.values["stroke"])
            tau = (4 * start["W"] - (p_exh0 - p_m0) * V_tot) / (4 * math.pi) - 1.2e5 * V_tot / (
                4 * math.pi
            )
            y[6] = (load.d * w0 - tau) / load.k / (load.kp * (1 / load.ti))
        consts = np.zeros(len(crank_window.WINDOW_CONSTANTS))
        ci = {n: i for i, n in enumerate(crank_window.WINDOW_CONSTANTS)}
        if load is not None:
            for n, v in (
                ("on", 1.0),
                ("w_ref", load.w_ref),
                ("kp", load.kp),
                ("ki", 1 / load.ti),
                ("kd", load.td),
                ("filter_time", load.filter_time),
                ("k_dyno", load.k),
                ("d_dyno", load.d),
                ("J_dyno", load.J),
            ):
                consts[ci[n]] = v
        else:
            consts[ci["filter_time"]] = 1.0
        records, latched, k = [], [], 0
        slots = [hist[c] for c in _ORDER]  # cylinder of each slot of the firing order
        T_exh = np.array([h["T_exhaust"] for h in slots])
        p_pk = np.array([h["p_max"] for h in slots])
        i_m_in, i_m_out, i_T, i_p = ci["m_in"], ci["m_out"], ci["T_exhaust"], ci["p_peak"]
        i_th, i_egr = ci["throttle"], ci["egr_area"]
        f_spark, f_phi, f_th, f_egr = sig["spark"], sig["phi"], sig["throttle"], sig["egr"]
        # the window records a (signals x steps) matrix: its column-major values as rows
        n_rec, n_steps = self._window_call.function.size_out(1)
        while y[0] < t_final - 1e-12:
            slot = k % 4
            t = float(y[0])
            spark, ph = f_spark(t), f_phi(t)
            rec = self._closed_cycle(y, spark, ph)
            slots[slot] = rec
            T_exh[slot], p_pk[slot] = rec["T_exhaust"], rec["p_max"]
            latched.append((slot, t, spark, ph, y[1], y[4], rec))
            comp, exp_, exh = slots[(k - 1) % 4], slots[(k - 2) % 4], slots[(k - 3) % 4]
            consts[i_m_in], consts[i_m_out] = rec["m_gas"], exh["m"]
            consts[i_T], consts[i_p] = T_exh.mean(), p_pk.mean()
            consts[i_th], consts[i_egr] = f_th(t), f_egr(t)
            tables = np.concatenate((comp["table"], exp_["table"]))
            y, rec_steps = self._window_call(y, tables[crank_window.TABLE_INDEX_T], consts)
            records.append(rec_steps.reshape(n_steps, n_rec))
            if not (y[1] > 0 and np.isfinite(y).all()):
                raise ParameterError(
                    f"engine stopped or diverged at t = {t:.4f} s (w = {y[1]:.3g} rad/s)"
                )
            k += 1
        cycles = [
            _record(_ORDER[sl], t, sp, ph, w, x, rec, self.values)
            for sl, t, sp, ph, w, x, rec in latched
        ]
        data = np.concatenate(records).T  # records: (steps, signals) blocks
        names = (
            "t",
            "w",
            "p_m",
            "T_m",
            "x_egr",
            "p_exh",
            "pid_integral",
            "pid_filter",
            "torque_brake",
            "torque_gas",
            "torque_friction",
            "torque_load",
            "mdot_cylinders",
            "mdot_throttle",
        )
        signals = dict(zip(names, data, strict=True))
        theta = np.arange(data.shape[1]) * (math.pi / crank_window.N_STEPS)
        return MultiCycleResult(
            signals["t"],
            theta,
            signals,
            cycles,
            time.perf_counter() - wall0,
            self.compile_time_s,
            {"windows": k, "emissions": self.emissions},
        )


@functools.lru_cache(maxsize=64)
def _burned_moles_per_kg(phi: float) -> float:
    """Moles of burned gas per kg [mol/kg] (frozen products at ``phi``)."""
    return float(thermo.GasMixture(phi).R_b) / thermo.R_UNIVERSAL


def _parabola_peak(theta: np.ndarray, p: np.ndarray, j: int) -> tuple[float, float]:
    if 0 < j < len(p) - 1:
        a, b, c = theta[j - 1 : j + 2]
        fa, fb, fc = p[j - 1 : j + 2]
        den = (a - b) * (a - c) * (b - c)
        A = (c * (fb - fa) + b * (fa - fc) + a * (fc - fb)) / den
        Bq = (c**2 * (fa - fb) + b**2 * (fc - fa) + a**2 * (fb - fc)) / den
        if A < 0 and a <= -Bq / (2 * A) <= c:
            t = -Bq / (2 * A)
            return float(t), float(fb + A * (t**2 - b**2) + Bq * (t - b))
    return float(theta[j]), float(p[j])


def _record(
    c: int, t: float, spark: float, phi: float, w: float, x_egr: float, rec: dict, v: dict
) -> CycleRecord:
    V_d = geometry.displaced_volume(v["bore"], v["stroke"])
    return CycleRecord(
        cylinder=c,
        t_start=t,
        spark_advance=spark,
        phi=phi,
        x_egr=float(x_egr),
        w_cycle=float(w),
        trapped_mass=float(rec["m"]),
        fuel_mass=float(rec["m_fuel"]),
        imep_gross=float(rec["W"] / V_d),
        p_max=rec["p_max"],
        theta_p_max=rec["theta_p_max"],
        T_exhaust=float(rec["T_exhaust"]),
        no_ppm=float(rec.get("no_ppm", math.nan)),
        co_ppm=float(rec.get("co_ppm", math.nan)),
        no_mol=float(rec.get("no_mol", math.nan)),
        co_mol=float(rec.get("co_mol", math.nan)),
        pressure=rec["table"],
    )
