"""Single-cylinder closed cycle, IVC (BDC) → EVO (BDC), as one CasADi function of crank angle.

The cycle runs from intake-valve closing at BDC (θ = −180°, crank angle from firing TDC)
to exhaust-valve opening at BDC (θ = +180°) at a constant speed (the thesis's two-zone
assumption, §4.1.1), with no residual gas unless a diluent fraction is given. Three
phases with switch angles that follow from the inputs *before* integrating:

1. **compression** (single zone, unburned, with wall heat): IVC → ``θ_c0``;
2. **combustion** (two zones, notes' corrected ``ṗ, Ṫ_u, Ṫ_b``): ``θ_c0`` → ``θ_c1``;
3. **expansion** (single zone, burned): ``θ_c1`` → EVO.

Wiebe: ``θ₀ = θ_spark + delay``; the combustion phase starts where ``x_b = ε_start``
(``θ_c0 = θ₀ + Δθ(−ln(1 − ε)/a)^(1/(m+1))``, 0.8° after θ₀ with the defaults) with a
burned kernel of that mass at the adiabatic flame temperature, and ends where
``x_b = 1 − ε_end`` (79° after θ₀ for a = 5, m = 2), where the tiny unburned remainder is
mixed in at constant volume and energy (:func:`~.thermo.mixed_temperature`). Both ``ε``
are 1e-5, so the kernel and the remainder move less than 1e-5 of the fuel energy.
Blizard–Keck: combustion from the spark (a kernel of radius ``r₀`` at the adiabatic flame
temperature) to EVO; the unburned zone vanishes smoothly as the flame reaches the walls.

Each phase is a CVODES integrator over a normalised ``τ ∈ [0, 1]``
(``θ = θ_a + τ(θ_b − θ_a)``) with its switch angles as parameters, and the phases are
chained inside one MX :class:`casadi.Function` (no Python loop), so one compiled function
serves every spark advance and burn duration, can be ``map``-ped over many cycles, and
CasADi's forward sensitivities flow through the whole chain (used by
:mod:`ptctrl.analysis.engine_sensitivity`). States are scaled (bar, 1000 K, 100 J).
With ``jit=True`` the right-hand sides are compiled to C and the chain is cached on disk
(:func:`ptctrl.cache.cache_dir`).

Energy: work ``W = ∫p dV`` and wall heat ``Q`` are integrated with the states; the
balance ``U(IVC) − U(EVO) = W + Q`` (``U`` including the releasable chemical energy)
holds exactly for the equations and measures the integration error
(``energy_balance_residual``, relative to the fuel energy).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict

import casadi as ca
import numpy as np

from ptctrl.cache import cached_jit_function, compiler_available, jit_options
from ptctrl.errors import ParameterError
from ptctrl.plant.engine import gas as mv_gas
from ptctrl.plant.engine.cylinder import burn, burned_kinetics, geometry, solution, thermo
from ptctrl.plant.engine.cylinder.conditions import (
    CycleConditions,
    CylinderGeometry,
    WiebeLaw,
)
from ptctrl.plant.engine.cylinder.rk4 import rk4_phase
from ptctrl.plant.engine.cylinder.solution import ClosedCycleSolution
from ptctrl.units import deg_to_rad, rpm_to_rad_s

__all__ = ["PHASES", "SCALES", "ClosedCycleModel"]

PHASES = ("compression", "combustion", "expansion")
_P_S, _T_S, _E_S = 1e5, 1e3, 1e2  # state scales: bar, 1000 K, 100 J
#: Scales of the integrated states ``(pressure [Pa], temperature [K], energy [J])``.
SCALES = (_P_S, _T_S, _E_S)
_IVC, _EVO = -math.pi, math.pi


_COMMON = (
    "bore",
    "stroke",
    "rod",
    "compression_ratio",
    "w",
    "m",
    "theta_spark",
    "phi",
    "x_dil",
    "T_ivc",
    "T_wall",
    "p_exhaust",
    "p_crankcase",
    "hohenberg_c",
    "hohenberg_offset",
    "lhv",
    "eps_start",
    "eps_end",
)
_BURN = {
    "wiebe": ("wiebe_a", "wiebe_m", "wiebe_duration", "wiebe_delay"),
    "bk": ("valve_diameter", "valve_lift", "kernel_radius"),
}


class ClosedCycleModel:
    """The closed cycle as one chained CasADi function (see the module docstring).

    Parameters
    ----------
    burn
        ``"wiebe"`` or ``"bk"`` (Blizard–Keck).
    points
        Output samples per phase (compression, combustion, expansion).
    rtol, atol
        CVODES tolerances on the scaled states.
    jit
        Compile the right-hand sides to C and cache the chain on disk.
    burned_gas
        ``"frozen"``: fixed product composition with ``γ_b(T)`` of 4.16 (the thesis's
        model, used by the multi-cycle engine); ``"equilibrium"``: dissociating products in
        11-species equilibrium (:class:`~.thermo.EquilibriumBurnedGas`, from the emissions
        package), which lowers the peak burned temperature by ~150 K.
    fixed
        Parameters by name whose values are folded into the expressions as constants (the
        entries of ``P`` are then ignored): a faster function for one engine.
    kinetics_stride
        Use every n-th output sample as a node of the NO/CO pass (coarser and faster).
    single_zone
        Integrator of the (smooth, non-stiff) compression and expansion: ``"cvodes"``
        (adaptive, reference) or ``"rk4"`` (classical Runge–Kutta with one step per output
        sample, compiled; several times cheaper at ≤ 5° steps).
    kinetics_method
        ``"cvodes"`` (adaptive, reference) or ``"sdirk"`` (fixed-step L-stable SDIRK2 with
        three substeps per node interval, compiled; several times faster).
    emissions
        Add the kinetic NO and CO of the burned zone (:mod:`.burned_kinetics`; needs the
        emissions package): signals ``NO_ppm``, ``CO_ppm``, ``NO_eq_ppm``, ``CO_eq_ppm``
        and the engine-out ``no_ppm``, ``co_ppm`` at EVO in the summary.
    """

    def __init__(
        self,
        burn: str = "wiebe",
        *,
        burned_gas: str = "frozen",
        emissions: bool = False,
        fixed: dict[str, float] | None = None,
        kinetics_stride: int = 1,
        kinetics_method: str = "cvodes",
        single_zone: str = "cvodes",
        points: tuple[int, int, int] = (36, 240, 90),
        rtol: float = 1e-8,
        atol: float = 1e-10,
        jit: bool = False,
    ) -> None:
        if burn not in _BURN:
            raise ParameterError(f"unknown burn law {burn!r}; use 'wiebe' or 'bk'")
        if burned_gas not in ("frozen", "equilibrium"):
            raise ParameterError(f"unknown burned-gas model {burned_gas!r}")
        self.burn = burn
        self.burned_gas = burned_gas
        if emissions and not burned_kinetics.kinetics_available():
            raise ParameterError("NO/CO kinetics need the emissions package (not available)")
        self.emissions = bool(emissions)
        self.fixed = {k: float(v) for k, v in (fixed or {}).items()}
        self.kinetics_stride = int(kinetics_stride)
        if kinetics_method not in ("cvodes", "sdirk"):
            raise ParameterError(f"unknown kinetics method {kinetics_method!r}")
        self.kinetics_method = kinetics_method
        self.kinetics_substeps = 3
        if single_zone not in ("cvodes", "rk4"):
            raise ParameterError(f"unknown single-zone integrator {single_zone!r}")
        self.single_zone = single_zone
        if self.emissions and any(n % self.kinetics_stride for n in points[1:]):
            raise ParameterError("combustion and expansion samples must be multiples of the stride")
        unknown = sorted(set(self.fixed) - set(_COMMON + _BURN[burn]))
        if unknown:
            raise ParameterError(f"unknown fixed closed-cycle parameters {unknown}")
        self.points = tuple(int(n) for n in points)
        self.rtol, self.atol = float(rtol), float(atol)
        self.jit = bool(jit) and compiler_available()
        self.parameter_names: tuple[str, ...] = _COMMON + _BURN[burn]
        self.compile_time_s = 0.0
        self._function: ca.Function | None = None
        self._observers: list[ca.Function] | None = None

    # -- parameters ------
    def parameter_vector(self, geo: CylinderGeometry, cond: CycleConditions) -> np.ndarray:
        """The flat parameter vector of ``geo`` and ``cond`` (validated)."""
        cond.validate()
        law = cond.burn
        if (self.burn == "wiebe") != isinstance(law, WiebeLaw):
            raise ParameterError(f"model built for burn law '{self.burn}', conditions use {law}")
        values = {
            **asdict(geo),
            "w": rpm_to_rad_s(cond.rpm),
            "m": cond.trapped_mass,
            "theta_spark": deg_to_rad(-cond.spark_advance_deg),
            "phi": cond.phi,
            "x_dil": cond.x_dil,
            "T_ivc": cond.T_ivc,
            "T_wall": cond.T_wall,
            "p_exhaust": cond.p_exhaust,
            "p_crankcase": cond.p_crankcase,
            "hohenberg_c": cond.hohenberg_c,
            "hohenberg_offset": cond.hohenberg_speed_offset,
            "lhv": cond.lhv,
            "eps_start": 1e-5,
            "eps_end": 1e-5,
        }
        if isinstance(law, WiebeLaw):
            values |= {
                "wiebe_a": law.a,
                "wiebe_m": law.m,
                "wiebe_duration": deg_to_rad(law.duration_deg),
                "wiebe_delay": deg_to_rad(law.delay_deg),
            }
        else:
            values |= asdict(law)
        return np.array([float(values[n]) for n in self.parameter_names])

    # -- model equations ------
    def parameters_by_name(self, P: ca.SX | ca.MX) -> dict[str, ca.SX]:
        """The entries of the parameter vector ``P`` by name (the argument ``q`` of the
        model equations); the :attr:`fixed` parameters are their constants instead."""
        return {n: self.fixed.get(n, P[i]) for i, n in enumerate(self.parameter_names)}

    def angles(self, P: ca.SX | ca.MX) -> tuple:
        """Switch angles ``(θ_c0, θ_c1)`` [rad] of the parameters ``P``."""
        return self.switch_angles(self.parameters_by_name(P))

    def switch_angles(self, q: dict) -> tuple:
        """Switch angles ``(θ_c0, θ_c1)`` [rad] of the parameters by name ``q``."""
        if self.burn == "bk":
            return q["theta_spark"], _EVO + 0 * q["theta_spark"]
        theta0 = q["theta_spark"] + q["wiebe_delay"]
        args = (theta0, q["wiebe_duration"], q["wiebe_a"], q["wiebe_m"])
        start = burn.wiebe_angle(q["eps_start"], *args)
        end = ca.fmin(burn.wiebe_angle(1 - q["eps_end"], *args), _EVO)
        return start, end

    def _common(self, q: dict, theta: ca.SX) -> dict:
        V = geometry.volume(theta, q["bore"], q["stroke"], q["rod"], q["compression_ratio"])
        dV = geometry.volume_derivative(theta, q["bore"], q["stroke"], q["rod"])
        gas = thermo.GasMixture(q["phi"], q["x_dil"], q["lhv"])
        return {
            "V": V,
            "dV": dV,
            "A_w": geometry.wall_area(V, q["bore"]),
            # the heat transfer and the inlet speed see the cycle's (latched) speed "w_sp"
            # where it differs from the crank speed "w" (multi-cycle engine)
            "sp": mv_gas.mean_piston_speed(q["stroke"], q.get("w_sp", q["w"])),
            "gas": gas,
            "burned": thermo.burned_gas_model(self.burned_gas, gas),
        }

    def _h(self, q: dict, c: dict, p: ca.SX, T: ca.SX) -> ca.SX:
        return thermo.hohenberg_coefficient(
            c["V"], p, T, c["sp"], q["hohenberg_c"], q["hohenberg_offset"]
        )

    def energy_index(self, k: int) -> int:
        """Index of the work state ``W`` in phase ``k`` (``Q`` follows it)."""
        return (1, 3, 2 if self.burned_gas == "equilibrium" else 1)[k]

    def state_size(self, k: int) -> int:
        """Number of scaled states of phase ``k``: ``p, W, Q`` (compression);
        ``p, T_u, T_b, W, Q[, y_e, y_b]`` (combustion; Blizard–Keck adds the entrained and
        burned mass fractions); ``p[, T], W, Q`` (expansion; T with equilibrium gas)."""
        if k == 1:
            return 5 if self.burn == "wiebe" else 7
        return self.energy_index(k) + 2

    def _burned_temperature(self, c: dict, p: ca.SX, m: ca.SX, x: ca.SX) -> ca.SX:
        """Temperature of the single burned zone (expansion)."""
        if self.burned_gas == "equilibrium":
            return x[1] * _T_S
        return p * c["V"] / (m * c["gas"].R_b)

    def _single_zone(self, q: dict, theta: ca.SX, x: ca.SX, burned: bool) -> dict:
        """Compression (unburned) or expansion (burned): per-radian rates and signals."""
        c = self._common(q, theta)
        gas, V, m = c["gas"], c["V"], q["m"]
        p = x[0] * _P_S
        T = self._burned_temperature(c, p, m, x) if burned else p * V / (m * gas.R_u)
        dQ = thermo.wall_heat_flow(self._h(q, c, p, T), c["A_w"], T, q["T_wall"]) / q["w"]
        if burned and self.burned_gas == "equilibrium":
            dp, dT = thermo.single_zone_rates_general(p, T, m, c["dV"], dQ, c["burned"])
            rates = [dp / _P_S, dT / _T_S]
        else:
            gamma = gas.gamma_b(T) if burned else gas.gamma_u(T)
            rates = [thermo.single_zone_pressure_rate(p, V, c["dV"], gamma, 0.0, dQ) / _P_S]
        rates += [p * c["dV"] / _E_S, dQ / _E_S]
        nan = ca.SX(math.nan)
        sig = {
            "p": p,
            "T_u": nan if burned else T,
            "T_b": T if burned else nan,
            "x_b": 1.0 if burned else 0.0,
            "m_b": m if burned else 0.0,
            "dQ_chem": 0.0,
            "dQ_wall": dQ,
            "U_t": nan,
            "S_L": nan,
            "r_flame": nan,
        }
        return {"rates": ca.vertcat(*rates), "signals": sig, "c": c}

    def _combustion(self, q: dict, theta: ca.SX, x: ca.SX) -> dict:
        """Two-zone combustion: per-radian rates and signals."""
        c = self._common(q, theta)
        gas, V, m, w = c["gas"], c["V"], q["m"], q["w"]
        p, T_u, T_b = x[0] * _P_S, x[1] * _T_S, x[2] * _T_S
        nan = ca.SX(math.nan)
        extra = {"U_t": nan, "S_L": nan, "r_flame": nan}
        dm_e = None
        if self.burn == "wiebe":
            # frozen outside the phase θ_c0 … θ_c1 (where the two-zone equations would
            # meet m_b -> 0 or m_u -> 0): an integrator that steps past a switch before it
            # is located, or whose Newton iterate on the crank angle lands just before the
            # start (multi-cycle engine), stays finite; the closed cycle stays inside
            args = self._wiebe_args(q)
            theta_start, theta_end = self.switch_angles(q)
            x_b = burn.wiebe_fraction(ca.fmin(ca.fmax(theta, theta_start), theta_end), *args)
            dm_b = ca.if_else(theta < theta_end, m * burn.wiebe_rate(theta, *args), 0.0)
        else:
            y_e, x_b = x[5], x[6]
            rho_u = p / (gas.R_u * T_u)
            v_b = c["burned"].properties(T_b, p)[3]
            V_f = x_b * m * v_b + (y_e - x_b) * m / rho_u  # 4.5
            h = geometry.clearance_height(V, q["bore"])
            radius, A_f = burn.flame_radius(V_f, h, q["bore"] / 2)
            S_L = burn.laminar_flame_speed(T_u, p, q["phi"], q["x_dil"])
            U_i = burn.inlet_gas_speed(q["bore"], q["valve_diameter"], q["valve_lift"], c["sp"])
            V_ivc = geometry.volume(_IVC, q["bore"], q["stroke"], q["rod"], q["compression_ratio"])
            rho_i = m / V_ivc
            U_t = burn.turbulent_speed(U_i, rho_u, rho_i)  # 4.3
            tau_b = burn.turbulence_length(q["valve_lift"], rho_u, rho_i) / S_L  # 4.4
            dm_e = rho_u * A_f * (U_t + S_L) / w  # 4.1, per radian
            dm_b = (rho_u * A_f * S_L + (y_e - x_b) * m / tau_b) / w  # 4.2
            extra = {"U_t": U_t, "S_L": S_L, "r_flame": radius}
        m_b = m * x_b
        m_u = m - m_b
        sx = ca.sqrt(x_b)
        Q_u = thermo.wall_heat_flow(self._h(q, c, p, T_u), c["A_w"] * (1 - sx), T_u, q["T_wall"])
        Q_b = thermo.wall_heat_flow(self._h(q, c, p, T_b), c["A_w"] * sx, T_b, q["T_wall"])
        Q_u, Q_b = Q_u / w, Q_b / w
        zone = (p, T_u, T_b, m_u, m_b, dm_b, c["dV"], Q_u, Q_b, gas)
        if self.burned_gas == "frozen":
            dp, dT_u, dT_b = thermo.two_zone_rates(*zone)
        else:
            dp, dT_u, dT_b = thermo.two_zone_rates_general(*zone, c["burned"])
        rates = [dp / _P_S, dT_u / _T_S, dT_b / _T_S, p * c["dV"] / _E_S, (Q_u + Q_b) / _E_S]
        if dm_e is not None:
            rates += [dm_e / m, dm_b / m]
        sig = {
            "p": p,
            "T_u": T_u,
            "T_b": T_b,
            "x_b": x_b,
            "m_b": m_b,
            "dQ_chem": gas.q_c * dm_b,
            "dQ_wall": Q_u + Q_b,
            **extra,
        }
        return {"rates": ca.vertcat(*rates), "signals": sig, "c": c}

    def phase_rates(self, k: int, q: dict, theta: ca.SX, x: ca.SX) -> dict:
        """Phase ``k`` (0 compression, 1 combustion, 2 expansion) at crank angle ``θ``:
        ``{"rates": dx/dθ of the scaled states, "signals": {...}, "c": {V, dV, gas, ...}}``
        for parameters by name ``q`` (the names of :attr:`parameter_names`)."""
        if k == 1:
            return self._combustion(q, theta, x)
        return self._single_zone(q, theta, x, burned=k == 2)

    # -- chain ------
    def _phase_daes(self) -> list[dict[str, ca.SX]]:
        P = ca.SX.sym("P", len(self.parameter_names))
        q = self.parameters_by_name(P)
        daes = []
        for k in range(3):
            x = ca.SX.sym(f"x{k}", self.state_size(k))
            tau, ta, tb = ca.SX.sym("tau"), ca.SX.sym("ta"), ca.SX.sym("tb")
            theta = ta + tau * (tb - ta)
            ode = (tb - ta) * self.phase_rates(k, q, theta, x)["rates"]
            daes.append({"x": x, "t": tau, "p": ca.vertcat(P, ta, tb), "ode": ode})
        return daes

    def start_of_combustion(self, q: dict, th: ca.SX, x1: ca.SX) -> ca.SX:
        """Combustion-phase state at ``θ_c0`` from the compression state ``x1`` (scaled).

        A burned kernel at the adiabatic flame temperature of the unburned gas (notes):
        the mass ``ε_start·m`` (Wiebe) or the sphere of radius ``r₀`` (Blizard–Keck); the
        pressure rises so that both zones fill the volume.
        """
        c = self._common(q, th)
        gas, burned_gas, V, m = c["gas"], c["burned"], c["V"], q["m"]
        p = x1[0] * _P_S
        T_u = p * V / (m * gas.R_u)
        T_ad = thermo.burned_temperature_at_enthalpy(gas.h_u(T_u), p, burned_gas)
        v_b = burned_gas.properties(T_ad, p)[3]
        if self.burn == "wiebe":
            y_b0 = q["eps_start"]
        else:
            h = geometry.clearance_height(V, q["bore"])
            V_f0, _ = burn.flame_geometry(q["kernel_radius"], h, q["bore"] / 2)
            y_b0 = V_f0 / (v_b * m)
        p_new = p * m * (y_b0 * v_b + (1 - y_b0) * gas.R_u * T_u / p) / V  # v ∝ 1/p
        x2 = [p_new / _P_S, T_u / _T_S, T_ad / _T_S, x1[1], x1[2]]
        if self.burn == "bk":
            x2 += [y_b0, y_b0]
        return ca.vertcat(*x2)

    def end_of_combustion(self, q: dict, th: ca.SX, xc: ca.SX) -> ca.SX:
        """Expansion-phase state at ``θ_c1``: the unburned remainder mixed in at constant
        volume and internal energy (:func:`~.thermo.mixed_temperature`)."""
        c = self._common(q, th)
        gas, burned_gas, V, m = c["gas"], c["burned"], c["V"], q["m"]
        p, T_u, T_b = xc[0] * _P_S, xc[1] * _T_S, xc[2] * _T_S
        x_b = burn.wiebe_fraction(th, *self._wiebe_args(q)) if self.burn == "wiebe" else xc[6]
        if self.burned_gas == "frozen":
            T_mix = thermo.mixed_temperature(m * (1 - x_b), T_u, m * x_b, T_b, gas)
            x3 = [m * gas.R_b * T_mix / V / _P_S]
        else:
            u_target = (1 - x_b) * gas.u_u(T_u) + x_b * _u_burned(burned_gas, T_b, p)
            T_mix = T_b
            for _ in range(3):
                h, hT, _, v, vT, _ = burned_gas.properties(T_mix, p)
                T_mix = T_mix - (h - p * v - u_target) / (hT - p * vT)
            x3 = [p * m * burned_gas.properties(T_mix, p)[3] / V / _P_S, T_mix / _T_S]
        k = self.energy_index(1)
        return ca.vertcat(*x3, xc[k], xc[k + 1])

    def _transitions(self) -> tuple[ca.Function, ca.Function, ca.Function]:
        P = ca.SX.sym("P", len(self.parameter_names))
        q = self.parameters_by_name(P)
        th = ca.SX.sym("theta")
        gas, m = thermo.GasMixture(q["phi"], q["x_dil"], q["lhv"]), q["m"]
        V0 = geometry.volume(_IVC, q["bore"], q["stroke"], q["rod"], q["compression_ratio"])
        start = ca.Function("ivc", [P], [ca.vertcat(m * gas.R_u * q["T_ivc"] / V0 / _P_S, 0, 0)])
        x1 = ca.SX.sym("x1", 3)
        soc = ca.Function("soc", [x1, P, th], [self.start_of_combustion(q, th, x1)])
        xc = ca.SX.sym("xc", self.state_size(1))
        eoc = ca.Function("eoc", [xc, P, th], [self.end_of_combustion(q, th, xc)])
        return start, soc, eoc

    def _wiebe_args(self, q: dict) -> tuple:
        theta0 = q["theta_spark"] + q["wiebe_delay"]
        return theta0, q["wiebe_duration"], q["wiebe_a"], q["wiebe_m"]

    def _summary_function(self) -> ca.Function:
        """Energy numbers from the parameters and the state at EVO."""
        P = ca.SX.sym("P", len(self.parameter_names))
        q = self.parameters_by_name(P)
        x_end = ca.SX.sym("x", self.state_size(2))
        c = self._common(q, _EVO)
        gas, m = c["gas"], q["m"]
        p_evo = x_end[0] * _P_S
        T_evo = self._burned_temperature(c, p_evo, m, x_end)
        k = self.energy_index(2)
        W, Q = x_end[k] * _E_S, x_end[k + 1] * _E_S
        U0 = m * gas.u_u(q["T_ivc"])
        U1 = m * _u_burned(c["burned"], T_evo, p_evo)
        E_chem = m * gas.q_c
        g = gas.gamma_b(T_evo)
        T_exh = T_evo * (q["p_exhaust"] / p_evo) ** ((g - 1) / g)  # 4.22 corrected
        m_fuel = m * gas.fuel_mass_fraction
        out = ca.vertcat(
            W,
            Q,
            E_chem,
            m_fuel * q["lhv"],
            U0,
            U1,
            (U0 - U1 - W - Q) / E_chem,
            T_evo,
            p_evo,
            T_exh,
            m_fuel,
        )
        return ca.Function("summary", [x_end, P], [out])

    SUMMARY = (
        "W",
        "Q",
        "E_chem",
        "E_fuel",
        "U_ivc",
        "U_evo",
        "residual",
        "T_evo",
        "p_evo",
        "T_exhaust",
        "m_fuel",
    )

    def integrator_options(self) -> dict:
        """CVODES options of the phase integrators (a subclass may change them; they are
        part of the compiled-code cache key)."""
        return {"abstol": self.atol, "reltol": self.rtol, "max_num_steps": 200_000}

    def _grids(self) -> list[np.ndarray]:
        return [np.linspace(0.0, 1.0, n + 1)[1:] for n in self.points]

    def _build_chain(self, jit_opts: dict) -> ca.Function:
        daes = self._phase_daes()
        opts = {**self.integrator_options(), **jit_opts}
        ints = [
            rk4_phase(f"cc_{PHASES[k]}", daes[k], len(grid), jit_opts)
            if k != 1 and self.single_zone == "rk4"
            else ca.integrator(f"cc_{PHASES[k]}", "cvodes", daes[k], 0.0, list(grid), opts)
            for k, grid in enumerate(self._grids())
        ]
        start, soc, eoc = self._transitions()
        P = ca.MX.sym("P", len(self.parameter_names))
        th0, th1 = self.angles(P)
        bounds = [(_IVC, th0), (th0, th1), (th1, _EVO)]
        x = start(P)
        outs = []
        for k, (ta, tb) in enumerate(bounds):
            if k == 1:
                x = soc(x, P, ta)
            elif k == 2:
                x = eoc(x, P, ta)
            xf = ints[k](x0=x, p=ca.vertcat(P, ta, tb))["xf"]
            outs.append(ca.horzcat(x, xf))
            x = xf[:, -1]
        summary = self._summary_function()(x, P)
        names = ["x_compression", "x_combustion", "x_expansion", "angles", "summary"]
        results = [*outs, ca.vertcat(th0, th1), summary]
        if self.emissions:
            results += burned_kinetics.kinetics_chain(self, P, outs, bounds, jit_opts)
            names += ["n_combustion", "n_expansion"]
        return ca.Function("closed_cycle", [P], results, ["P"], names)

    def _key(self) -> str:
        h = hashlib.sha256()
        for dae in self._phase_daes():
            fn = ca.Function("f", [dae["x"], dae["t"], dae["p"]], [dae["ode"]])
            h.update(fn.serialize().encode())
        for fn in (*self._transitions(), self._summary_function()):
            h.update(fn.serialize().encode())
        h.update(repr((self.points, self.emissions, self.kinetics_stride)).encode())
        h.update(repr((self.kinetics_method, self.kinetics_substeps, self.single_zone)).encode())
        h.update(repr(sorted(self.integrator_options().items())).encode())
        h.update(repr(jit_options("", "")["jit_options"]["flags"]).encode())
        if self.emissions:
            h.update(burned_kinetics.fingerprint().encode())
        h.update(ca.__version__.encode())
        return h.hexdigest()[:32]

    @property
    def function(self) -> ca.Function:
        """``closed_cycle(P) -> (x_compression, x_combustion, x_expansion, angles, summary)``."""
        if self._function is None:
            if self.jit:
                self._function, self.compile_time_s = cached_jit_function(
                    f"closed_cycle_{self.burn}", self._key(), self._build_chain
                )
            else:
                self._function = self._build_chain({})
        return self._function

    def observers(self) -> list[ca.Function]:
        """Per phase ``obs(x, θ, P) -> signals`` (SX), in :data:`OBSERVED` order."""
        if self._observers is None:
            self._observers = solution.observer_functions(self)
        return self._observers

    OBSERVED = solution.OBSERVED

    # -- evaluation ------
    def solve(self, geo: CylinderGeometry, cond: CycleConditions) -> ClosedCycleSolution:
        """Run one closed cycle and evaluate every signal on the output grid."""
        P = self.parameter_vector(geo, cond)
        out = self.function(P)
        return self.solution_from(P, [np.array(o) for o in out], geo, cond)

    def solution_from(
        self, P: np.ndarray, out: list[np.ndarray], geo: CylinderGeometry, cond: CycleConditions
    ) -> ClosedCycleSolution:
        """Assemble a :class:`ClosedCycleSolution` from the raw outputs of :attr:`function`."""
        return solution.assemble(self, P, out, geo, cond)


def _u_burned(burned: thermo.FrozenBurnedGas | thermo.EquilibriumBurnedGas, T, p):
    """Internal energy ``h − p v`` of the burned gas [J/kg]."""
    h, _, _, v, _, _ = burned.properties(T, p)
    return h - p * v
