"""``ptctrl export mpc``: the throttle MPC's real-time-iteration step as standalone C.

Per control-model variant (converter ``open`` and ``locked``) the step is

1. **Linearisation and condensing**, one CasADi function generated as C by CasADi's code
   generator (:func:`rti_qp_function`): the stage map linearised at the warm start (one
   mapped call of ``stage_jac``, the terminal residual likewise), the generalised
   Gauss–Newton QP of :class:`ptctrl.mpc.solvers.RtiSolver` (Hessian ``blockdiag(J_rᵀJ_r)``
   plus ``1e-9`` on the diagonal and the problem's ``step_damping`` on the inputs', the
   gradient ``J_rᵀr + ∇c``, gaps and path constraints linearised), *condensed*: the
   states eliminated through the linearised dynamics (``X_0`` is fixed), leaving a dense
   QP in the ``N·nU`` input steps with box bounds and ``N·nh`` general rows. The inputs
   that do not enter the dynamics (the soft constraints' slacks) are ordered first, so
   the Cholesky factor of the QP's normal matrix keeps their zeros. Rows are scaled to
   unit norm, the objective to unit largest curvature.
2. **The QP**, by ptctrl's own dense primal–dual interior-point solver
   (``templates/ptctrl_qp.c``; the algorithm of :mod:`ptctrl.export.dense_qp`): Mehrotra
   predictor–corrector, cold start, at most :data:`~ptctrl.export.dense_qp.MAX_ITER`
   iterations, static workspace.
3. **The update** ``w ← c + T·Δu`` (the condensing's affine map back to the full
   iterate), the path constraints' multipliers, and the pedals to apply (the first
   stage's throttle and brake clipped to their bounds and made exclusive,
   :func:`ptctrl.mpc.receding_horizon.exclusive_pedals`).

The reference in Python is :class:`RtiStep`: the same CasADi function (compiled into
ptctrl's cache, or in CasADi's virtual machine) and
:func:`~ptctrl.export.dense_qp.solve_dense_qp` in NumPy, the same algorithm the C runs,
in the C's order of operations. It is the RTI of ``rti-hpipm`` (ptctrl's closed-loop default) with
the QP condensed and solved by this interior-point method in place of HPIPM: the same QP
(strictly convex in the inputs, so one solution), a different solver and tolerance (how
far apart the two are is measured by the test and ``benchmarks/bench_mpc_c.py``).

No allocation inside the step: the generated code and the QP solver work on static
arrays in ``ptctrl_mpc.c`` sized at export time.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.cache import shared_library_function
from ptctrl.errors import PtctrlError
from ptctrl.export import dense_qp
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.receding_horizon import RecedingHorizon, exclusive_pedals
from ptctrl.mpc.transcription import Transcription

__all__ = [
    "CONTROLLERS",
    "QP_OUTPUTS",
    "VARIANTS",
    "MpcExport",
    "RtiStep",
    "build_exported",
    "export_mpc",
    "input_order",
    "path_multipliers",
    "rti_qp_function",
    "write_qp_solver",
]

#: Controllers the exporter knows; only the throttle MPC is generated yet.
CONTROLLERS = ("throttle-mpc", "shift-mpc")
#: Control-model variants exported (one C step each).
VARIANTS = ("open", "locked")
#: Outputs of :func:`rti_qp_function`, in order.
QP_OUTPUTS = ("H", "g", "A", "lba", "uba", "lbx", "ubx", "T", "c", "lam_scale")


def input_order(tr: Transcription) -> np.ndarray:
    """Order of the condensed QP's variables: index into ``vec(ΔU)`` (stage-major).

    Inputs that do not enter the dynamics (structurally zero columns of the stage
    Jacobian ``J_F``: the soft constraints' slacks) come first, then the others, each
    group stage by stage: eliminating the slacks first keeps the Cholesky factor sparse
    (a slack touches its own stage's rows only)."""
    JF = tr.stage_jac.sparsity_out(tr.stage_jac.name_out().index("J_F"))
    touched = {int(c) for c in JF.get_col()}
    free = [i for i in range(tr.nU) if tr.nX + i not in touched]
    rest = [i for i in range(tr.nU) if tr.nX + i in touched]
    return np.array([k * tr.nU + i for grp in (free, rest) for k in range(tr.N) for i in grp])


def rti_qp_function(tr: Transcription, name: str = "rti_qp") -> ca.Function:
    """``(X0, P, w0) -> (H, g, A, lba, uba, lbx, ubx, T, c, lam_scale)``: the condensed,
    scaled QP of one real-time iteration of ``tr`` and the map back to the iterate.

    Parameters of the function
    --------------------------
    X0
        Augmented initial state, scaled (``tr.parameters(X0, P)[:nX]``).
    P
        Stage parameters ``(nP, N + 1)`` (column per stage: ratio, efficiency, grade
        [rad], engine-torque state [N m], reference speed [m/s]).
    w0
        Warm start (scaled decision vector, clipped to the bounds inside).

    Outputs: the QP ``min ½zᵀHz + gᵀz, lba ≤ Az ≤ uba, lbx ≤ z ≤ ubx`` in the input steps
    ``z`` (ordered by :func:`input_order`; ``H``, ``A`` dense), the new iterate
    ``w = c + T z`` (``T`` sparse) and ``lam_scale``, by which the QP's row multipliers
    become the path constraints' multipliers of the unscaled QP.
    """
    N, nX, nU, nP = tr.N, tr.nX, tr.nU, tr.nP
    nV = nX + nU
    n = tr.n_w
    X0 = ca.MX.sym("X0", nX)
    P = ca.MX.sym("P", nP, N + 1)
    w0 = ca.MX.sym("w0", n)
    # bounds as in RtiSolver.solve: states free (ranges=False), X_0 fixed
    lb_const, ub_const = tr.bounds(np.zeros(nX + nP * (N + 1)), ranges=False)
    fixed = np.zeros(n, bool)
    fixed[tr.x_slice(0)] = True
    lo = ca.MX(ca.DM(np.where(fixed, 0.0, lb_const)))
    hi = ca.MX(ca.DM(np.where(fixed, 0.0, ub_const)))
    pad = ca.MX(n - nX, 1)
    lbw = lo + ca.vertcat(X0, pad)
    ubw = hi + ca.vertcat(X0, pad)
    w = ca.fmin(ca.fmax(w0, lbw), ubw)
    V = ca.reshape(w[: N * nV], nV, N)
    # the stage linearisation with common subexpressions merged (about 28 % fewer
    # operations than the transcription's stage_jac on the throttle MPC; same values)
    sj = tr.stage_jac
    sx_in = sj.sx_in()
    stage_jac = ca.Function(f"{name}_stage", sx_in, sj.call(sx_in), {"cse": True})
    Xn, h, r, _, JF, Jh, Jr, Jc = stage_jac.map(N)(V[:nX, :], V[nX:, :], P[:, :N])
    XN = w[N * nV :]
    rN, JrN = tr.terminal_jac(XN, P[:, N])
    damp = np.concatenate([np.full(nX, 1e-9), np.full(nU, 1e-9 + tr.problem.step_damping)])
    nz = N * nU
    order = input_order(tr)
    # the permutation z -> vec(dU): dU = Pm z, built in so every matrix is in z's order
    Pm_dm = ca.DM(ca.Sparsity.triplet(nz, nz, list(order), list(range(nz))), 1.0)
    # condensing: the linearised gaps give dX_{k+1} = Ax_k dX_k + Bu_k dU_k + gap_k with
    # dX_0 = 0 (X_0 fixed), so dV_k = M_k z + m_k; the QP in z alone is strictly convex
    # (the inputs' damping and regularisation) and has the same solution as the sparse one
    S, s = ca.MX(nX, nz), ca.MX(nX, 1)
    Hc, gc = ca.MX(nz, nz), ca.MX(nz, 1)
    Ac, lbc, ubc, T_parts, c_parts = [], [], [], [], []
    for k in range(N):
        cols = slice(k * nV, (k + 1) * nV)
        Jk = Jr[:, cols]
        Hk = ca.mtimes(Jk.T, Jk) + ca.DM(np.diag(damp))
        gk = ca.mtimes(Jk.T, r[:, k]) + Jc[:, cols].T
        Ek = ca.MX(Pm_dm[k * nU : (k + 1) * nU, :])
        Mk = ca.vertcat(S, Ek)
        mk = ca.vertcat(s, ca.MX(nU, 1))
        Hc += ca.mtimes([Mk.T, Hk, Mk])
        gc += ca.mtimes(Mk.T, ca.mtimes(Hk, mk) + gk)
        Jhk = Jh[:, cols]
        Ac.append(ca.mtimes(Jhk, Mk))
        rest = ca.mtimes(Jhk, mk) + h[:, k]
        lbc.append(ca.DM(tr.lbh) - rest)
        ubc.append(ca.DM(tr.ubh) - rest)
        T_parts += [S, Ek]
        c_parts += [V[:nX, k] + s, V[nX:, k]]
        JFk = JF[:, cols]
        Xnext = V[:nX, k + 1] if k + 1 < N else XN
        gap = Xn[:, k] - Xnext
        S = ca.mtimes(JFk[:, :nX], S) + ca.mtimes(JFk[:, nX:], Ek)
        s = ca.mtimes(JFk[:, :nX], s) + gap
    HN = ca.mtimes(JrN.T, JrN) + ca.DM(np.eye(nX) * 1e-9)
    Hc += ca.mtimes([S.T, HN, S])
    gc += ca.mtimes(S.T, ca.mtimes(HN, s) + ca.mtimes(JrN.T, rN))
    T_parts.append(S)
    c_parts.append(XN + s)
    Hc = 0.5 * (Hc + Hc.T)  # exactly symmetric in floating point
    A = ca.vertcat(*Ac)
    # the input bounds in z's order (an infinite bound stays infinite)
    U_z = ca.vec(V[nX:, :])[list(order)]
    lbx = ca.DM(np.tile(tr.lbU, N)[order]) - U_z
    ubx = ca.DM(np.tile(tr.ubU, N)[order]) - U_z
    # rows scaled to unit norm (their magnitudes differ by orders: pedal rates, engine
    # speed /100, speed band), the objective to a unit largest curvature (same solution)
    row = 1.0 / ca.fmax(ca.sqrt(ca.sum2(A**2)), 1e-12)
    obj = 1.0 / ca.fmax(ca.mmax(ca.diag(Hc)), 1e-12)
    return ca.Function(
        name,
        [X0, P, w0],
        [
            ca.densify(obj * Hc),
            ca.densify(obj * gc),
            ca.densify(row * A),
            ca.densify(row * ca.vertcat(*lbc)),
            ca.densify(row * ca.vertcat(*ubc)),
            ca.densify(lbx),
            ca.densify(ubx),
            ca.vertcat(*T_parts),
            ca.densify(ca.vertcat(*c_parts)),
            ca.densify(row / obj),
        ],
        ["X0", "P", "w0"],
        list(QP_OUTPUTS),
    )


def path_multipliers(tr: Transcription, lam: np.ndarray) -> np.ndarray:
    """The path-constraint part (``N * nh``) of a multiplier vector: the step's ``lam0``
    from either its own output or the sparse RTI's (``N * (nX + nh)``) multipliers."""
    lam = np.asarray(lam, float).ravel()
    if lam.size == tr.N * tr.nh:
        return lam
    return lam.reshape(tr.N, tr.nX + tr.nh)[:, tr.nX :].ravel()


@dataclass
class RtiStep:
    """The exported step in Python: :func:`rti_qp_function` evaluated by CasADi, the QP by
    :func:`~ptctrl.export.dense_qp.solve_dense_qp` (the C solver's algorithm).

    ``step(X0_scaled, P (N+1, nP), w0, lam0) -> (pedals, w, lam)``; the arrays are the
    C step's inputs and outputs, number for number. ``lam0`` is accepted for the C
    interface's sake and not used (the interior-point QP starts cold). After a step,
    :attr:`last` holds the QP's result (iterations, convergence).

    With ``jit`` (default, as :class:`ptctrl.mpc.solvers.RtiSolver`) the function is
    CasADi's generated C compiled once into the cache
    (:func:`ptctrl.cache.shared_library_function`, ``-O1``; about 10 s per variant, then
    loaded), otherwise it runs in CasADi's virtual machine (slower; the same arithmetic).
    The update ``w = c + T z`` runs in the C's order too (see :mod:`ptctrl.export.dense_qp`
    for why the order matters).
    """

    tr: Transcription
    jit: bool = True
    function: ca.Function = field(init=False, repr=False)
    last: dense_qp.DenseQpResult | None = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        f = rti_qp_function(self.tr)
        self.function = shared_library_function(f) if self.jit else f

    def step(
        self, X0: np.ndarray, P: np.ndarray, w0: np.ndarray, lam0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One RTI step (``P`` as :meth:`Transcription.stage_parameters` gives it)."""
        del lam0  # the interior-point QP starts cold
        out = self.function(X0, np.asarray(P, float).T, w0)
        H, g, A, lba, uba, lbx, ubx = (np.array(o) for o in out[:7])
        T_nz = np.array(out[7].nonzeros())
        c, lam_scale = (np.array(o).ravel() for o in out[8:])
        res = dense_qp.solve_dense_qp(H, g, A, lba, uba, lbx, ubx)
        self.last = res
        # w = c + T z column by column, as the exported C adds it (the same rounding: T
        # carries the condensing's state sensitivities, up to ~1e6, whose terms cancel)
        sp = self.function.sparsity_out(QP_OUTPUTS.index("T"))
        colind, row = sp.colind(), np.array(sp.row(), int)
        w = c.copy()
        for j in range(sp.size2()):
            k = slice(colind[j], colind[j + 1])
            w[row[k]] += T_nz[k] * res.x[j]
        lam = lam_scale * res.lam_a
        u0 = self.tr.u_slice(0).start
        th = min(max(w[u0], self.tr.lbU[0]), self.tr.ubU[0])
        br = min(max(w[u0 + 1], self.tr.lbU[1]), self.tr.ubU[1])
        pedals = np.array(exclusive_pedals(th, br))
        return pedals, np.asarray(w).ravel(), lam


@dataclass(frozen=True)
class MpcExport:
    """What :func:`export_mpc` wrote.

    Attributes
    ----------
    directory
        Output directory (C sources, header, harness, Makefile-free: ``cc -O2 *.c -lm``).
    sizes
        Per variant: ``nX, nU, nP, N, n_w, n_lam, sz_arg, sz_res, sz_iw, sz_w`` and the
        static memory of its buffers [bytes].
    sample_time
        Controller period [s].
    files
        Files written.
    """

    directory: Path
    sizes: dict[str, dict[str, int]]
    sample_time: float
    files: tuple[str, ...]

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "directory": str(self.directory),
            "sample_time_s": self.sample_time,
            "sizes": self.sizes,
            "files": list(self.files),
        }


def _sizes(f: ca.Function, tr: Transcription) -> dict[str, int]:
    nz, m = tr.N * tr.nU, tr.N * tr.nh
    sz = {
        "nX": tr.nX,
        "nU": tr.nU,
        "nP": tr.nP,
        "N": tr.N,
        "n_w": tr.n_w,
        "n_lam": m,
        "nz": nz,
        "sz_arg": int(f.sz_arg()),
        "sz_res": int(f.sz_res()),
        "sz_iw": max(int(f.sz_iw()), 1),
        "sz_w": max(int(f.sz_w()), 1),
        "t_nnz": int(f.sparsity_out(QP_OUTPUTS.index("T")).nnz()),
        "qp_work_doubles": nz * nz + m * nz + 3 * nz + 18 * (m + nz),
        "qp_work_ints": m + m * nz + nz + nz * nz,
    }
    # every static array of the step in ptctrl_mpc.c (the C's sizeof sum, tested):
    # CasADi's pointer and work arrays, the QP's data and solution, the QP's workspace
    qp_doubles = nz * nz + nz + m * nz + 2 * m + 2 * nz + sz["t_nnz"] + tr.n_w + m
    sol_doubles = 2 * nz + m
    sz["static_bytes"] = (
        8 * (sz["sz_arg"] + sz["sz_res"] + sz["sz_iw"] + sz["sz_w"])
        + 8 * (qp_doubles + sol_doubles + sz["qp_work_doubles"])
        + 4 * sz["qp_work_ints"]
    )
    return sz


#: ptctrl's dense interior-point QP solver in C (package data, shipped with the export).
QP_SOURCE: str = (
    resources.files("ptctrl.export").joinpath("templates", "ptctrl_qp.c").read_text("utf-8")
)

_QP_HEADER = """\
/* ptctrl_qp.h: ptctrl's dense interior-point QP solver (ptctrl_qp.c), settings from
 * ptctrl.export.dense_qp (the Python reference of the same algorithm). */
#ifndef PTCTRL_QP_H
#define PTCTRL_QP_H

#define PTCTRL_QP_INF {inf!r}
#define PTCTRL_QP_MAX_ITER {max_iter}
#define PTCTRL_QP_TOL {tol!r}
#define PTCTRL_QP_TOL_MU {tol_mu!r}
#define PTCTRL_QP_TAU {tau!r}
/* workspace for n variables and m rows */
#define PTCTRL_QP_WORK_DOUBLES(n, m) ((n) * (n) + (m) * (n) + 3 * (n) + 18 * ((m) + (n)))
#define PTCTRL_QP_WORK_INTS(n, m) ((m) + (m) * (n) + (n) + (n) * (n))

/* Solve min 1/2 x'Hx + g'x, lba <= Ax <= uba, lbx <= x <= ubx (H n x n symmetric,
 * A m x n, both column-major). Outputs x[n], the multipliers lam_a[m], lam_x[n]
 * (positive at an active upper side), the iterations taken. Returns 0 converged,
 * 1 iteration cap reached (the last iterate is returned), -1 normal matrix not positive
 * definite. */
int ptctrl_qp_solve(int n, int m, const double* H, const double* g, const double* A,
                    const double* lba, const double* uba, const double* lbx,
                    const double* ubx, double* x, double* lam_a, double* lam_x,
                    int* iterations, double* work, int* iwork);

#endif
"""

_HEADER = """\
/* ptctrl_mpc.h: the throttle MPC's real-time-iteration step, generated by ptctrl
 * (ptctrl export mpc) from CasADi {casadi}. Standalone C99, no allocation, no Python.
 *
 * One step per sample (sample time {dt} s), one function per control-model variant:
 *   ptctrl_mpc_step_open    converter open (slipping)
 *   ptctrl_mpc_step_locked  lock-up clutch locked
 * Each does one Gauss-Newton real-time iteration: the stage map linearised at the warm
 * start and the QP condensed onto the input steps (rti_qp_<v>.c, CasADi-generated),
 * that QP solved by ptctrl's dense primal-dual interior-point method (ptctrl_qp.c, at
 * most PTCTRL_QP_MAX_ITER iterations, cold start), the update w <- c + T dz.
 * It is the QP of ptctrl's closed-loop default rti-hpipm solved by another method to a
 * tolerance: it matches ptctrl.export.mpc_c.RtiStep (the same algorithm in Python) to
 * <= 1e-6 relative, and rti-hpipm's iterate to the difference docs/how-to/export-an-mpc.md
 * reports (benchmarks/bench_mpc_c.py measures it).
 *
 * Inputs (all double, SI unless stated; all vectors column-major):
 *   X0[nX]        augmented initial state, SCALED: (x, throttle_prev, brake_prev,
 *                 v_prev [m/s]) divided elementwise by PTCTRL_MPC_<V>_SCALE. x is the
 *                 control model's state estimate (names in PTCTRL_MPC_<V>_STATES);
 *                 throttle_prev, brake_prev [0..1] the pedals applied last sample.
 *   P[nP*(N+1)]   stage parameters, column k for stage k = 0..N:
 *                 [overall gear ratio [1], gear efficiency [1], road grade [rad],
 *                  engine-torque state T_m [N m] (measured now, held), reference
 *                  speed preview v_ref(t + k*dt) [m/s]]
 *   w0[n_w]       warm start (scaled decision vector [X_0,U_0,...,X_N], U_k =
 *                 [throttle, brake, slack_engine, slack_speed]): the previous plan's
 *                 controls shifted one sample with the states simulated from X0.
 *   lam0[n_lam]   not used (the interior-point QP starts cold every step); kept so the
 *                 interface does not depend on the QP solver. May be NULL.
 * Outputs:
 *   pedals[2]     throttle [0..1], brake [0..1] to apply (clipped, never both > 0)
 *   w[n_w]        the new iterate (the next sample's warm start, shifted)
 *   lam[n_lam]    the path constraints' multipliers
 * Return value: 0 on success; 1 when the QP hit its iteration cap (the outputs are its
 * last iterate, feasible to its residual); -1 when the QP's normal matrix was not
 * positive definite; -2 when the generated linearisation failed. On nonzero apply a
 * fallback (the previous plan shifted).
 *
 * Memory: every buffer is static in ptctrl_mpc.c; PTCTRL_MPC_<V>_STATIC_BYTES is the
 * size of those of variant <V>, ptctrl_mpc_static_bytes() their sizeof total.
 */
#ifndef PTCTRL_MPC_H
#define PTCTRL_MPC_H

#define PTCTRL_MPC_SAMPLE_TIME {dt}
{defines}
/* One RTI step of variant open/locked; the arrays are the caller's (sizes above). */
int ptctrl_mpc_step_open(const double* X0, const double* P, const double* w0,
                         const double* lam0, double* pedals, double* w, double* lam);
int ptctrl_mpc_step_locked(const double* X0, const double* P, const double* w0,
                           const double* lam0, double* pedals, double* w, double* lam);
/* QP iterations of the last step (either variant). */
int ptctrl_mpc_qp_iterations(void);
/* Static memory of all buffers of both steps [bytes] (sizeof of the static arrays). */
long ptctrl_mpc_static_bytes(void);

#endif
"""

_WRAPPER = """\
/* ptctrl_mpc.c: static buffers and the step entry points (no malloc). */
#include "ptctrl_mpc.h"
#include "ptctrl_qp.h"
#include "rti_qp_open.h"
#include "rti_qp_locked.h"

static int qp_iterations;
int ptctrl_mpc_qp_iterations(void) {{ return qp_iterations; }}

{statics}
long ptctrl_mpc_static_bytes(void) {{ return {sizeof_sum}; }}
"""

_STATIC = """\
static const casadi_real* arg_{v}[{sz_arg}];
static casadi_real* res_{v}[{sz_res}];
static casadi_int iw_{v}[{sz_iw}];
static casadi_real w_{v}[{sz_w}];
static double H_{v}[{nz} * {nz}], g_{v}[{nz}], A_{v}[{m} * {nz}], lba_{v}[{m}], uba_{v}[{m}];
static double lbx_{v}[{nz}], ubx_{v}[{nz}], T_{v}[{t_nnz}], c_{v}[{n_w}], ls_{v}[{m}];
static double z_{v}[{nz}], lama_{v}[{m}], lamx_{v}[{nz}];
static double qpw_{v}[PTCTRL_QP_WORK_DOUBLES({nz}, {m})];
static int qpiw_{v}[PTCTRL_QP_WORK_INTS({nz}, {m})];

int ptctrl_mpc_step_{v}(const double* X0, const double* P, const double* w0,
                        const double* lam0, double* pedals, double* w, double* lam) {{
  (void)lam0; /* the interior-point QP starts cold */
  arg_{v}[0] = X0; arg_{v}[1] = P; arg_{v}[2] = w0;
  res_{v}[0] = H_{v}; res_{v}[1] = g_{v}; res_{v}[2] = A_{v}; res_{v}[3] = lba_{v};
  res_{v}[4] = uba_{v}; res_{v}[5] = lbx_{v}; res_{v}[6] = ubx_{v}; res_{v}[7] = T_{v};
  res_{v}[8] = c_{v}; res_{v}[9] = ls_{v};
  if (rti_qp_{v}(arg_{v}, res_{v}, iw_{v}, w_{v}, 0)) return -2;
  int flag = ptctrl_qp_solve({nz}, {m}, H_{v}, g_{v}, A_{v}, lba_{v}, uba_{v}, lbx_{v},
                             ubx_{v}, z_{v}, lama_{v}, lamx_{v}, &qp_iterations, qpw_{v},
                             qpiw_{v});
  if (flag < 0) return flag;
  /* w = c + T z, T in CasADi's compressed-column form */
  const casadi_int* sp = rti_qp_{v}_sparsity_out(7);
  const casadi_int ncol = sp[1], *colind = sp + 2, *row = sp + 3 + ncol;
  for (int i = 0; i < {n_w}; ++i) w[i] = c_{v}[i];
  for (casadi_int j = 0; j < ncol; ++j)
    for (casadi_int k = colind[j]; k < colind[j + 1]; ++k) w[row[k]] += T_{v}[k] * z_{v}[j];
  for (int i = 0; i < {m}; ++i) lam[i] = ls_{v}[i] * lama_{v}[i];
  /* the first stage's pedals, clipped to their bounds, at most one applied */
  double th = w[{u0}], br = w[{u0} + 1];
  th = th < {th_lo!r} ? {th_lo!r} : (th > {th_hi!r} ? {th_hi!r} : th);
  br = br < {br_lo!r} ? {br_lo!r} : (br > {br_hi!r} ? {br_hi!r} : br);
  if (th > 0.0 && br > 0.0) {{
    if (th >= br) br = 0.0; else th = 0.0;
  }}
  pedals[0] = th; pedals[1] = br;
  return flag;
}}
"""

_SIZEOF = (
    "sizeof arg_{v} + sizeof res_{v} + sizeof iw_{v} + sizeof w_{v} + sizeof H_{v}"
    " + sizeof g_{v} + sizeof A_{v} + sizeof lba_{v} + sizeof uba_{v} + sizeof lbx_{v}"
    " + sizeof ubx_{v} + sizeof T_{v} + sizeof c_{v} + sizeof ls_{v} + sizeof z_{v}"
    " + sizeof lama_{v} + sizeof lamx_{v} + sizeof qpw_{v} + sizeof qpiw_{v}"
)

_HARNESS = """\
/* main.c: replay recorded inputs through the step; print outputs and timing.
 * Input file (text, whitespace-separated doubles), one record per step:
 *   variant (0 open, 1 locked), X0[nX], P[nP*(N+1)], w0[n_w], lam0[n_lam]
 * Output (stdout): per step "pedals[2] w[n_w] lam[n_lam]" in %.17g, then on stderr
 * the p50/p99 step time [us] and the static memory [bytes]. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ptctrl_mpc.h"

#define MAXW \\
  (PTCTRL_MPC_OPEN_N_W > PTCTRL_MPC_LOCKED_N_W \\
   ? PTCTRL_MPC_OPEN_N_W : PTCTRL_MPC_LOCKED_N_W)
#define MAXL \\
  (PTCTRL_MPC_OPEN_N_LAM > PTCTRL_MPC_LOCKED_N_LAM \\
   ? PTCTRL_MPC_OPEN_N_LAM : PTCTRL_MPC_LOCKED_N_LAM)
#define MAXX \\
  (PTCTRL_MPC_OPEN_NX > PTCTRL_MPC_LOCKED_NX \\
   ? PTCTRL_MPC_OPEN_NX : PTCTRL_MPC_LOCKED_NX)
#define MAXP \\
  (PTCTRL_MPC_OPEN_NP_TOTAL > PTCTRL_MPC_LOCKED_NP_TOTAL \\
   ? PTCTRL_MPC_OPEN_NP_TOTAL : PTCTRL_MPC_LOCKED_NP_TOTAL)
#define MAXSTEPS 200000

static double X0[MAXX], P[MAXP], w0[MAXW], lam0[MAXL], w[MAXW], lam[MAXL], pedals[2];
static double times_us[MAXSTEPS];

static int read_n(FILE* f, double* x, int n) {
  for (int i = 0; i < n; ++i) if (fscanf(f, "%lf", &x[i]) != 1) return 0;
  return 1;
}

static int cmp(const void* a, const void* b) {
  double d = *(const double*)a - *(const double*)b;
  return (d > 0) - (d < 0);
}

int main(int argc, char** argv) {
  FILE* f = argc > 1 ? fopen(argv[1], "r") : stdin;
  int repeats = argc > 2 ? atoi(argv[2]) : 1;
  if (!f) { fprintf(stderr, "cannot open %s\\n", argv[1]); return 2; }
  if (repeats < 1) repeats = 1;
  int steps = 0;
  double v;
  while (steps < MAXSTEPS && fscanf(f, "%lf", &v) == 1) {
    int locked = v > 0.5;
    int nx = locked ? PTCTRL_MPC_LOCKED_NX : PTCTRL_MPC_OPEN_NX;
    int np = locked ? PTCTRL_MPC_LOCKED_NP_TOTAL : PTCTRL_MPC_OPEN_NP_TOTAL;
    int nw = locked ? PTCTRL_MPC_LOCKED_N_W : PTCTRL_MPC_OPEN_N_W;
    int nl = locked ? PTCTRL_MPC_LOCKED_N_LAM : PTCTRL_MPC_OPEN_N_LAM;
    if (!(read_n(f, X0, nx) && read_n(f, P, np) && read_n(f, w0, nw) && read_n(f, lam0, nl))) {
      fprintf(stderr, "truncated record %d\\n", steps); return 2;
    }
    double best = 1e300;
    for (int r = 0; r < repeats; ++r) {
      struct timespec t0, t1;
      clock_gettime(CLOCK_MONOTONIC, &t0);
      int flag = locked ? ptctrl_mpc_step_locked(X0, P, w0, lam0, pedals, w, lam)
                        : ptctrl_mpc_step_open(X0, P, w0, lam0, pedals, w, lam);
      clock_gettime(CLOCK_MONOTONIC, &t1);
      if (flag) fprintf(stderr, "step %d returned %d\\n", steps, flag);
      double us = 1e6 * (t1.tv_sec - t0.tv_sec) + 1e-3 * (t1.tv_nsec - t0.tv_nsec);
      if (us < best) best = us;
    }
    times_us[steps++] = best;
    printf("%.17g %.17g", pedals[0], pedals[1]);
    for (int i = 0; i < nw; ++i) printf(" %.17g", w[i]);
    for (int i = 0; i < nl; ++i) printf(" %.17g", lam[i]);
    printf("\\n");
  }
  if (steps == 0) { fprintf(stderr, "no records\\n"); return 2; }
  qsort(times_us, steps, sizeof(double), cmp);
  double p50 = times_us[(int)(0.50 * (steps - 1))];
  double p99 = times_us[(int)(0.99 * (steps - 1))];
  fprintf(stderr, "steps %d\\nstep_time_p50_us %.2f\\nstep_time_p99_us %.2f\\n"
          "static_memory_bytes %ld\\n", steps, p50, p99, ptctrl_mpc_static_bytes());
  return 0;
}
"""


def _receding_horizon(params: Mapping[str, float] | None, problem: MpcProblem) -> RecedingHorizon:
    from ptctrl.powertrain import default_parameters

    values = dict(default_parameters(overrides=dict(params or {})))
    return RecedingHorizon(values, problem)


def write_qp_solver(directory: str | Path) -> tuple[str, str]:
    """Write ``ptctrl_qp.c`` and ``ptctrl_qp.h`` (settings from
    :mod:`ptctrl.export.dense_qp`) into ``directory``; returns the file names."""
    directory = Path(directory)
    header = _QP_HEADER.format(
        inf=dense_qp.INF,
        max_iter=dense_qp.MAX_ITER,
        tol=dense_qp.TOL,
        tol_mu=dense_qp.TOL_MU,
        tau=dense_qp.TAU,
    )
    (directory / "ptctrl_qp.h").write_text(header)
    (directory / "ptctrl_qp.c").write_text(QP_SOURCE)
    return "ptctrl_qp.c", "ptctrl_qp.h"


def export_mpc(
    out: str | Path,
    *,
    controller: str = "throttle-mpc",
    params: Mapping[str, float] | None = None,
    problem: MpcProblem | None = None,
) -> MpcExport:
    """Write the throttle MPC's RTI step as standalone C into ``out``: the generated
    linearisation and condensing ``rti_qp_<variant>.c/.h``, the QP solver
    ``ptctrl_qp.c/.h``, the interface ``ptctrl_mpc.h``, the static buffers and entry
    points ``ptctrl_mpc.c`` and the harness ``main.c``.

    Parameters
    ----------
    out
        Directory (created; existing files of the same names are overwritten).
    controller
        ``"throttle-mpc"`` (``"shift-mpc"`` is refused: not exported yet).
    params
        Parameter overrides of the control models (by path).
    problem
        The MPC problem (default :class:`~ptctrl.mpc.problem.MpcProblem`, as the
        closed loop's ``throttle-mpc`` at 0.1 s).

    Raises
    ------
    PtctrlError
        Another controller than ``throttle-mpc``.
    """
    if controller != "throttle-mpc":
        raise PtctrlError(
            f"--controller {controller}: only throttle-mpc is exported to C yet"
            " (the shift MPC's gear enumeration is not generated)"
        )
    problem = problem or MpcProblem()
    rh = _receding_horizon(params, problem)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: list[str] = []
    sizes: dict[str, dict[str, int]] = {}
    defines: list[str] = []
    statics: list[str] = []
    for v in VARIANTS:
        tr = rh.variant(v).tr
        f = rti_qp_function(tr, f"rti_qp_{v}")
        cg = ca.CodeGenerator(f"rti_qp_{v}.c", {"with_header": True, "casadi_int": "long long int"})
        cg.add(f)
        cg.generate(str(out) + "/")
        files += [f"rti_qp_{v}.c", f"rti_qp_{v}.h"]
        sz = _sizes(f, tr)
        sizes[v] = sz
        V = v.upper()
        defines.append(f"/* variant {v} */")
        for key in ("nX", "nU", "nP", "N", "n_w", "n_lam"):
            defines.append(f"#define PTCTRL_MPC_{V}_{key.upper()} {sz[key]}")
        defines.append(f"#define PTCTRL_MPC_{V}_NP_TOTAL {tr.nP * (tr.N + 1)}")
        defines.append(f"#define PTCTRL_MPC_{V}_STATIC_BYTES {sz['static_bytes']}L")
        scale = ", ".join(f"{s:.17g}" for s in tr.scale)
        defines.append(f"#define PTCTRL_MPC_{V}_SCALE {{{scale}}}")
        names = [*tr.model.x_names, "throttle_prev", "brake_prev", "v_prev"]
        defines.append(f'#define PTCTRL_MPC_{V}_STATES "{" ".join(names)}"')
        defines.append("")
        keys = ("sz_arg", "sz_res", "sz_iw", "sz_w", "nz", "t_nnz", "n_w")
        statics.append(
            _STATIC.format(
                v=v,
                m=sz["n_lam"],
                u0=tr.u_slice(0).start,
                th_lo=float(tr.lbU[0]),
                th_hi=float(tr.ubU[0]),
                br_lo=float(tr.lbU[1]),
                br_hi=float(tr.ubU[1]),
                **{k: sz[k] for k in keys},
            )
        )
    header = _HEADER.format(
        casadi=ca.__version__, dt=repr(problem.sample_time), defines="\n".join(defines)
    )
    sizeof_sum = "(long)(" + " + ".join(_SIZEOF.format(v=v) for v in VARIANTS) + ")"
    (out / "ptctrl_mpc.h").write_text(header)
    write_qp_solver(out)
    (out / "ptctrl_mpc.c").write_text(
        _WRAPPER.format(statics="\n".join(statics), sizeof_sum=sizeof_sum)
    )
    (out / "main.c").write_text(_HARNESS)
    files += ["ptctrl_mpc.h", "ptctrl_qp.h", "ptctrl_qp.c", "ptctrl_mpc.c", "main.c"]
    return MpcExport(out, sizes, problem.sample_time, tuple(files))


def build_exported(directory: str | Path, *, compiler: str | None = None) -> Path:
    """Build the exported directory with ``cc -O2 *.c -lm``; returns the harness binary.

    Raises
    ------
    PtctrlError
        No C compiler, or the build failed (its first error line).
    """
    directory = Path(directory)
    cc = compiler or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise PtctrlError("no C compiler found (cc or gcc on PATH)")
    exe = directory / "ptctrl_mpc_harness"
    sources = sorted(str(p.name) for p in directory.glob("*.c"))
    proc = subprocess.run(
        [cc, "-O2", *sources, "-lm", "-o", exe.name],
        cwd=directory,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        first = next((ln for ln in proc.stderr.splitlines() if "error" in ln), proc.stderr[:200])
        raise PtctrlError(f"building {directory} failed: {first}")
    return exe
