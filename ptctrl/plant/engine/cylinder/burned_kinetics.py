"""NO and CO kinetics of the burned zone, integrated after the thermodynamics.

The emissions package (:mod:`ptctrl.plant.engine.emissions`) gives the 11-species
equilibrium and the corrected Zeldovich NO (4.39) and CO (4.40) rates
``dN_i/dt = f(T_b, c_e, V_b, N_i)`` with ``c_e`` the equilibrium concentrations at
``(T_b, p, Φ)``. NO and CO do not feed back into the thermodynamics, so they are
integrated in a second pass of the same chained CasADi function (no Python loop): at each
output sample of the combustion and expansion phases the equilibrium at ``T_b``, ``p`` is
evaluated once, *outside* CVODES's Newton iteration, and fed as an input of a small
two-state integrator. This keeps the equilibrium solve off the stiff thermodynamic
integration (the issue's prototype measured about twice the speed). The equilibrium is
evaluated at the output samples and interpolated linearly in between (second order in the
spacing, 0.33° in the combustion phase by default; halving it moves engine-out NO by
< 0.01 %).

States: ``N_NO``, ``N_CO`` [µmol], zero at the start of combustion (CO relaxes to its
equilibrium within microseconds). The burned zone is the two-zone model's burned zone
during combustion and the whole charge in the expansion; after EVO the composition is
frozen, so the values at EVO are the engine-out values. ppm are moles per mole of burned
gas, ``n_b = pV_b/(R̄T_b)``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel

__all__ = [
    "KINETIC_SIGNALS",
    "burned_zone_function",
    "fingerprint",
    "kinetic_signals",
    "kinetics_available",
    "kinetics_chain",
]

_N_S = 1e-6  # state scale: µmol
#: Signals added to a closed-cycle solution by the kinetics pass.
KINETIC_SIGNALS = ("NO_ppm", "CO_ppm", "NO_eq_ppm", "CO_eq_ppm")


def kinetics_available() -> bool:
    """True when the emissions package provides the equilibrium and the NO/CO rates."""
    try:
        from ptctrl.plant.engine.emissions import equilibrium, kinetics  # noqa: F401
    except ImportError:
        return False
    return hasattr(kinetics, "no_rate_from_equilibrium")


def _emissions():
    from ptctrl.plant.engine.emissions import equilibrium, kinetics

    return equilibrium, kinetics


def burned_zone_function(model: ClosedCycleModel, k: int) -> ca.Function:
    """``(x, θ, P) -> [T_b, p, V_b]`` of phase ``k`` (1 combustion, 2 expansion) (SX)."""
    P = ca.SX.sym("P", len(model.parameter_names))
    q = model.parameters_by_name(P)
    th = ca.SX.sym("theta")
    x = ca.SX.sym("x", model.state_size(k))
    out = model.phase_rates(k, q, th, x)
    s, c = out["signals"], out["c"]
    T_b, p = s["T_b"], s["p"]
    V_b = s["m_b"] * c["burned"].properties(T_b, p)[3] if k == 1 else c["V"]
    return ca.Function(f"burned_zone{k}", [x, th, P], [ca.vertcat(T_b, p, V_b)])


def fingerprint() -> str:
    """Serialized equilibrium and rate expressions (part of the compiled-code cache key)."""
    eq, kin = _emissions()
    T, V, n = ca.SX.sym("T"), ca.SX.sym("V"), ca.SX.sym("n")
    c = ca.SX.sym("c", 11)
    rates = ca.Function(
        "r",
        [T, c, V, n],
        [kin.no_rate_from_equilibrium(T, c, V, n), kin.co_rate_from_equilibrium(T, c, V, n)],
    )
    return eq.equilibrium_mole_fractions.serialize() + rates.serialize()


def _rates_integrator(model: ClosedCycleModel, n: int, k: int, jit_opts: dict) -> ca.Function:
    """Integrator of ``N_NO, N_CO`` over phase ``k`` on its ``n`` output intervals.

    Control column ``j`` holds ``[τ_j, T_b, V_b, c_e(11)]`` at both ends of interval ``j``;
    the rates use their linear interpolation in ``τ``, so the inputs are continuous across
    the interval boundaries (CO relaxes within microseconds: jumps would make CVODES
    resolve a boundary layer at every boundary).
    """
    _, kin = _emissions()
    n_state = ca.SX.sym("n", 2)
    u = ca.SX.sym("u", 1 + 2 * 13)
    w, ta, tb, tau = ca.SX.sym("w"), ca.SX.sym("ta"), ca.SX.sym("tb"), ca.SX.sym("tau")
    s = (tau - u[0]) * n
    v = u[1:14] + s * (u[14:27] - u[1:14])
    T_b, V_b, c_e = v[0], v[1], v[2:]
    n_no, n_co = n_state[0] * _N_S, n_state[1] * _N_S
    rates = ca.vertcat(
        kin.no_rate_from_equilibrium(T_b, c_e, V_b, n_no),
        kin.co_rate_from_equilibrium(T_b, c_e, V_b, n_co),
    )
    ode = (tb - ta) / w * rates / _N_S
    dae = {"x": n_state, "u": u, "p": ca.vertcat(w, ta, tb), "t": tau, "ode": ode}
    grid = list(np.linspace(0.0, 1.0, n + 1)[1:])
    # NO, CO of a cycle are 1-100 µmol: 1e-8 µmol absolute is far below any figure of interest
    opts = {"abstol": 1e-8, "reltol": model.rtol, "max_num_steps": 100_000}
    return ca.integrator(f"kinetics{k}", "cvodes", dae, 0.0, grid, {**opts, **jit_opts})


def _sdirk_step(model: ClosedCycleModel, substeps: int) -> ca.Function:
    """One node interval of the NO/CO pass by an L-stable SDIRK2 (Alexander), in SX.

    ``(N [µmol], node data at both ends [T_b, V_b, c_e(11)] × 2, dt [s]) -> N``. NO and CO
    are decoupled, so each stage is a scalar Newton solve per species (3 iterations; CO
    is linear in ``N_CO``, so one is exact); the inputs are interpolated linearly as in
    the CVODES pass. L-stability damps the microsecond CO relaxation at any step.
    """
    _, kin = _emissions()
    n = ca.SX.sym("n", 2)
    u = ca.SX.sym("u", 26)
    dt = ca.SX.sym("dt")
    g = 1 - 1 / math.sqrt(2)

    def rate(y: ca.SX, s: float | ca.SX) -> ca.SX:
        v = u[0:13] + s * (u[13:26] - u[0:13])
        T_b, V_b, c_e = v[0], v[1], v[2:]
        return (
            ca.vertcat(
                kin.no_rate_from_equilibrium(T_b, c_e, V_b, y[0] * _N_S),
                kin.co_rate_from_equilibrium(T_b, c_e, V_b, y[1] * _N_S),
            )
            / _N_S
        )

    ysym = ca.SX.sym("y", 2)
    ssym = ca.SX.sym("s")
    r = rate(ysym, ssym)
    rate_fn = ca.Function("r", [ysym, ssym, u], [r, ca.diag(ca.jacobian(r, ysym))])
    h = dt / substeps
    y = n
    for j in range(substeps):
        s0 = j / substeps
        stages: list[ca.SX] = []
        for c, base in ((g, y), (1.0, None)):
            start = y if base is not None else y + (1 - g) * h * stages[0]
            Y = start
            for _ in range(3):
                f, df = rate_fn(Y, s0 + c / substeps, u)
                Y = Y - (Y - start - g * h * f) / (1 - g * h * df)
            stages.append((Y - start) / (g * h))
        y = y + h * ((1 - g) * stages[0] + g * stages[1])
    return ca.Function("kinetics_step", [n, u, dt], [y])


def _sdirk_pass(model: ClosedCycleModel, n: int, k: int, jit_opts: dict) -> ca.Function:
    """``(N0, nodes [13 × (n+1)], dt) -> N at the nodes [2 × (n+1)]`` (compiled loop)."""
    acc = _sdirk_step(model, model.kinetics_substeps).mapaccum(f"kin_acc{k}", n)
    N0, nodes, dt = ca.MX.sym("N0", 2), ca.MX.sym("nodes", 13, n + 1), ca.MX.sym("dt")
    traj = acc(N0, ca.vertcat(nodes[:, :-1], nodes[:, 1:]), dt)
    return ca.Function(f"kinetics_sdirk{k}", [N0, nodes, dt], [ca.horzcat(N0, traj)], jit_opts)


def kinetics_chain(
    model: ClosedCycleModel, P: ca.MX, thermo: list[ca.MX], bounds: list[tuple], jit_opts: dict
) -> list[ca.MX]:
    """MX trajectories ``[K_combustion, K_expansion]`` (2 × samples, µmol) of NO and CO.

    ``thermo`` are the phase state trajectories of the chain (initial column included),
    ``bounds`` the phase angle intervals. The kinetics use every ``model.kinetics_stride``-th
    sample as a node (the phase's sample count must be a multiple of it). ``jit_opts`` are
    the chain's JIT options (empty when it is not compiled), for the pass's functions.
    """
    eq, _ = _emissions()
    w = P[model.parameter_names.index("w")]
    phi = P[model.parameter_names.index("phi")]
    stride = model.kinetics_stride
    T, pp, ph = ca.SX.sym("T"), ca.SX.sym("p"), ca.SX.sym("phi")
    # compiled with the model's JIT options: the equilibrium is the cost of this pass
    equilibrium = ca.Function(
        "equilibrium", [T, pp, ph], [eq.equilibrium_mole_fractions(T, pp, ph)], jit_opts
    )
    n0 = ca.MX.zeros(2, 1)
    outs = []
    for k in (1, 2):
        n = model.points[k] // stride
        cols = list(range(0, n * stride + 1, stride))
        X = thermo[k][:, cols]
        ta, tb = bounds[k]
        tau = np.linspace(0.0, 1.0, n + 1)
        theta = ta + ca.DM(tau).T * (tb - ta)
        zone = burned_zone_function(model, k).map(n + 1)(X, theta, ca.repmat(P, 1, n + 1))
        T_b, p, V_b = zone[0, :], zone[1, :], zone[2, :]
        X_e = equilibrium.map(n + 1)(T_b, p, ca.repmat(phi, 1, n + 1))
        # [i]_e = X_i p/(R̄ T) in mol/cm³ (R̄ = 8.314e6 Pa·cm³/(mol·K))
        c_e = X_e * ca.repmat(p / (8.314462618e6 * T_b), 11, 1)
        node = ca.vertcat(T_b, V_b, c_e)
        if model.kinetics_method == "sdirk":
            traj = _sdirk_pass(model, n, k, jit_opts)(n0, node, (tb - ta) / (n * w))
            outs.append(traj)
            n0 = traj[:, -1]
            continue
        u = ca.vertcat(ca.DM(tau[:-1]).T, node[:, :-1], node[:, 1:])
        nf = _rates_integrator(model, n, k, jit_opts)(x0=n0, u=u, p=ca.vertcat(w, ta, tb))["xf"]
        outs.append(ca.horzcat(n0, nf))
        n0 = nf[:, -1]
    return outs


def kinetic_signals(
    model: ClosedCycleModel,
    P: np.ndarray,
    thermo: list[np.ndarray],
    K: list[np.ndarray],
    bounds: list[tuple],
) -> dict[str, np.ndarray]:
    """ppm of kinetic and equilibrium NO, CO on the output grid (NaN in the compression)."""
    eq, _ = _emissions()
    i_no, i_co = eq.species_index("NO"), eq.species_index("CO")
    phi = P[model.parameter_names.index("phi")]
    cols: dict[str, list[np.ndarray]] = {name: [] for name in KINETIC_SIGNALS}
    for name in KINETIC_SIGNALS:
        cols[name].append(np.full(thermo[0].shape[1], np.nan))
    for j, k in enumerate((1, 2)):
        X = np.asarray(thermo[k])
        n = X.shape[1]
        ta, tb = bounds[k]
        theta = ta + np.linspace(0.0, 1.0, n) * (tb - ta)
        zone = np.array(
            burned_zone_function(model, k).map(n)(
                X, theta.reshape(1, -1), np.tile(P.reshape(-1, 1), (1, n))
            )
        )
        T_b, p, V_b = zone
        n_b = p * V_b / (8.314462618 * T_b)
        X_e = np.array(eq.equilibrium_mole_fractions.map(n)(T_b, p, np.full(n, phi)))
        K_j = np.asarray(K[j])
        coarse = np.linspace(0.0, 1.0, K_j.shape[1])
        fine = np.linspace(0.0, 1.0, n)
        N = np.vstack([np.interp(fine, coarse, K_j[r]) for r in range(2)]) * _N_S
        cols["NO_ppm"].append(1e6 * N[0] / n_b)
        cols["CO_ppm"].append(1e6 * N[1] / n_b)
        cols["NO_eq_ppm"].append(1e6 * X_e[i_no])
        cols["CO_eq_ppm"].append(1e6 * X_e[i_co])
    return {name: np.concatenate(v) for name, v in cols.items()}
