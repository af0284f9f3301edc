"""The crank, manifold and dynamometer over one 180° window: a compiled fixed-step RK4.

Used by :class:`~ptctrl.plant.engine.cylinder.cycle_sim.CycleResolvedEngine`. In each
window the four cylinders are in intake, compression, expansion and exhaust (firing order
1-2-4-3 at 180°); the compressing and expanding cylinders' pressures come from their
closed-cycle tables (half a step apart), the open ones see the manifold pressures. The
slider-crank factors at the RK stage angles are the same in every window and are folded in
as constants, as are the engine's parameter values, so one compiled function per engine
serves every window. Crank (§4.1.6), throttle 4.23/4.24, manifolds 4.26/4.27/4.31, EGR
4.33 and tail pipe 4.32 as in :class:`~ptctrl.plant.engine.multicycle.MultiCycleEngine`;
the dynamometer of §4.1.7 (PID 4.46 on speed, PMDC machine 4.47–4.48).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ptctrl.plant.engine import gas
from ptctrl.plant.engine.cylinder import crank, geometry

__all__ = [
    "BUILD",
    "N_STEPS",
    "PSI_GRID",
    "TABLE_INDEX_T",
    "WINDOW_CONSTANTS",
    "build_window",
    "kinematics",
    "step_function",
]

BUILD = "window-v6"  # part of the cache key: change with _build_window
N_STEPS = 60  # RK4 steps per 180° window (3°); the pressure tables have half that spacing
WINDOW_CONSTANTS = (
    "m_in",
    "m_out",
    "T_exhaust",
    "p_peak",
    "throttle",
    "egr_area",
    "on",
    "w_ref",
    "kp",
    "ki",
    "kd",
    "filter_time",
    "k_dyno",
    "d_dyno",
    "J_dyno",
)


def kinematics(values: dict[str, float]) -> np.ndarray:
    """Slider-crank factors at every RK stage angle of a window (the same in every
    window): rows ``[dV/dθ of the 4 cylinders, J_eff, Σ s's'', Σ piston-friction
    factor]`` for stages 0, ½, 1 of each step (3 × 7 rows, one column per step)."""
    v = values
    B, S, L = v["bore"], v["stroke"], v["rod"]
    film = {
        "mu": v["oil_viscosity"],
        "skirt_length": v["skirt_length"],
        "skirt_clearance": v["skirt_clearance"],
        "ring_length": v["ring_length"],
        "film_a1": v["film_a1"],
        "film_a2": v["film_a2"],
    }
    phi = ca.SX.sym("phi")
    psis = [-2 * math.pi + phi, -math.pi + phi, phi, math.pi + phi]  # in, comp, exp, exh
    rows = [geometry.volume_derivative(a, B, S, L) for a in psis]
    rows.append(crank.effective_inertia(v["J"], v["m_rot"], v["m_rec"], psis, S, L))
    rows.append(-crank.inertia_torque(1.0, psis, 1.0, S, L))  # Σ s' s''
    rows.append(sum((crank.piston_friction_torque(a, 1.0, B, S, L, **film) for a in psis), 0.0))
    fn = ca.Function("kin", [phi], [ca.vertcat(*rows)])
    h = math.pi / N_STEPS
    base = np.arange(N_STEPS) * h
    return np.vstack([np.array(fn.map(N_STEPS)(base + d)) for d in (0.0, h / 2, h)])


def step_function(values: dict[str, float]) -> ca.Function:
    """One RK4 step (3°) of the crank, manifold and dynamometer states (SX).

    ``y = [t, w, p_m, T_m, x_egr, p_exh, ∫e, e_f]``; ``tab`` the pressures of the
    compressing and expanding cylinders at the step's 0, ½ and 1; ``kin`` the
    kinematic factors of :meth:`_kinematics`; ``c`` the window constants.
    """
    q = dict(values)  # numbers: CasADi folds every parameter-only subexpression
    y = ca.SX.sym("y", 8)
    tab = ca.SX.sym("tab", 6)
    kin = ca.SX.sym("kin", 21)
    c = ca.SX.sym("c", len(WINDOW_CONSTANTS))
    k = dict(zip(WINDOW_CONSTANTS, ca.vertsplit(c), strict=True))
    V_d = geometry.displaced_volume(q["bore"], q["stroke"])
    R, gam, pil = q["R_gas"], q["gamma"], q["pi_lin"]

    def rhs(yv: ca.SX, stage: int) -> tuple[ca.SX, ca.SX]:
        w, p_m, T_m, x, p_x = yv[1], yv[2], yv[3], yv[4], yv[5]
        kn = kin[7 * stage : 7 * stage + 7]
        dVs, J, ss, pf = kn[0:4], kn[4], kn[5], kn[6]
        pres = [p_m, tab[stage], tab[3 + stage], p_x]
        tau_gas = sum(((pres[j] - q["p_crankcase"]) * dVs[j] for j in range(4)), 0.0)
        tau_in = -q["m_rec"] * ss * w**2
        fmep = crank.chen_flynn_fmep(
            k["p_peak"],
            gas.mean_piston_speed(q["stroke"], w),
            q["fmep_a"],
            q["fmep_b"],
            q["fmep_c"],
            q["fmep_d"],
        )
        tau_f = pf * w + q["joint_damping"] * w + fmep * 4 * V_d / (4 * math.pi)
        e = k["w_ref"] - w
        current = k["kp"] * (e + k["ki"] * yv[6] + k["kd"] * (e - yv[7]) / k["filter_time"])
        tau_load = k["on"] * (k["k_dyno"] * current - k["d_dyno"] * w)
        dw = k["on"] * (tau_gas + tau_in - tau_f + tau_load) / (J + k["J_dyno"])
        a_th = gas.throttle_area(
            gas.throttle_angle(k["throttle"], q["throttle_angle_closed"]),
            q["throttle_bore"],
            q["throttle_pin"],
            q["throttle_angle_closed"],
            q["throttle_leak_area"],
        )
        mdot_th = gas.orifice_flow(
            q["throttle_cd"] * (a_th + q["bypass_area"]),
            q["p_amb"],
            q["T_amb"],
            p_m,
            T_m,
            gam,
            R,
            pil,
        )
        s_th = gas.upstream_weight(q["p_amb"], p_m, pil)
        T_x = k["T_exhaust"]
        mdot_egr = gas.orifice_flow(q["egr_cd"] * k["egr_area"], p_x, T_x, p_m, T_m, gam, R, pil)
        s_egr = gas.upstream_weight(p_x, p_m, pil)
        T_egr = T_x - q["egr_cooler_effectiveness"] * (T_x - q["T_coolant"])
        mdot_exh = gas.restriction_flow(
            q["exhaust_cd"] * q["exhaust_area"],
            p_x,
            T_x,
            q["p_amb"],
            q["T_amb"],
            R,
            q["exhaust_dp_reg"],
        )
        mdot_cyl = k["m_in"] * dVs[0] * w / V_d
        dp_m, dT_m = gas.manifold_derivatives(
            p_m,
            T_m,
            q["V_intake"],
            [
                (mdot_th, s_th * q["T_amb"] + (1 - s_th) * T_m),
                (mdot_egr, s_egr * T_egr + (1 - s_egr) * T_m),
            ],
            mdot_cyl,
            gam,
            R,
        )
        dx = (mdot_egr * s_egr * (1 - x) - mdot_th * s_th * x) / (p_m * q["V_intake"] / (R * T_m))
        dp_x = R * T_x / q["V_exhaust"] * (k["m_out"] * -dVs[3] * w / V_d - mdot_exh - mdot_egr)
        rate = ca.vertcat(1.0, dw, dp_m, dT_m, dx, dp_x, e, (e - yv[7]) / k["filter_time"])
        rec = ca.vertcat(tau_gas + tau_in - tau_f, tau_gas, tau_f, tau_load, mdot_cyl, mdot_th)
        return rate / w, rec

    h = math.pi / N_STEPS
    k1, rec = rhs(y, 0)
    k2, _ = rhs(y + h / 2 * k1, 1)
    k3, _ = rhs(y + h / 2 * k2, 1)
    k4, _ = rhs(y + h * k3, 2)
    y_next = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("crank_step", [y, tab, kin, c], [y_next, ca.vertcat(y, rec)])


def build_window(values: dict[str, float], jit_opts: dict) -> ca.Function:
    """The window as one function; with JIT the whole 90-step loop is compiled to C."""
    acc = step_function(values).mapaccum("crank_acc", N_STEPS)
    y, tab, c = (
        ca.MX.sym("y", 8),
        ca.MX.sym("tab", 6, N_STEPS),
        ca.MX.sym("c", len(WINDOW_CONSTANTS)),
    )
    Y, rec = acc(y, tab, ca.DM(kinematics(values)), c)  # the kinematics are constants
    return ca.Function("crank_window", [y, tab, c], [Y[:, -1], rec], jit_opts)


PSI_GRID = np.linspace(-math.pi, math.pi, 4 * N_STEPS + 1)
# rows of the window's table input: compression cylinder at each step's 0, ½, 1 step (its
# table's first half, ψ in [−π, 0]), then the expansion cylinder (second half, ψ in [0, π])
_J = 2 * np.arange(N_STEPS)
TABLE_INDEX = np.vstack(
    [_J, _J + 1, _J + 2, *(4 * N_STEPS + 1 + 2 * N_STEPS + _J + d for d in (0, 1, 2))]
)
TABLE_INDEX_T = np.ascontiguousarray(TABLE_INDEX.T)  # the (steps, 6) layout of the buffer
