"""``ptctrl export mpc``: the throttle MPC's real-time-iteration step as standalone C.

The step is one CasADi function per control-model variant (converter ``open`` and
``locked``), built symbolically from the transcription's stage functions and generated
as C by CasADi's code generator:

1. **Linearisation** of the stage map at the warm start: one mapped call of
   ``stage_jac`` gives per stage the successor state, path constraints, least-squares
   residual, other cost and their Jacobians; the terminal residual likewise.
2. **The QP**: the generalised Gauss–Newton Hessian ``blockdiag(J_rᵀJ_r)`` (plus
   ``1e-9`` on the diagonal and the problem's ``step_damping`` on the inputs' diagonal),
   the gradient ``J_rᵀr + ∇c``, the gap and path constraints linearised — exactly the QP
   of :class:`ptctrl.mpc.solvers.RtiSolver` — solved by CasADi's ``qrqp`` (an active-set
   QP solver written in CasADi's own runtime, so it generates as plain C; HPIPM, OSQP and
   qpOASES behind CasADi do not generate).
3. **The update** ``w ← w + Δw``, the new multipliers, and the pedals to apply (the first
   stage's throttle and brake clipped to their bounds and made exclusive,
   :func:`ptctrl.mpc.receding_horizon.exclusive_pedals`).

The reference in Python is :class:`QrqpRtiStep`: the same CasADi function evaluated by
CasADi's virtual machine, the Python solver path the C reproduces. It is the RTI of
``rti-hpipm`` (ptctrl's closed-loop default) with qrqp in place of HPIPM: the same QP, a
different QP solver (how far apart the two are is measured by the test and the benchmark).

No allocation inside the step: the generated code works on caller-given buffers; the
harness and the wrapper (``ptctrl_mpc.c``) hold them as static arrays sized by the
function's ``sz_arg``, ``sz_res``, ``sz_iw``, ``sz_w``.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.receding_horizon import RecedingHorizon
from ptctrl.mpc.transcription import Transcription

__all__ = [
    "CONTROLLERS",
    "VARIANTS",
    "MpcExport",
    "QrqpRtiStep",
    "build_exported",
    "export_mpc",
    "path_multipliers",
    "rti_step_function",
]

#: Controllers the exporter knows; only the throttle MPC is generated yet.
CONTROLLERS = ("throttle-mpc", "shift-mpc")
#: Control-model variants exported (one C step each).
VARIANTS = ("open", "locked")
#: qrqp settings: silent, no exception on a failed QP (the flag comes back instead).
QRQP_OPTIONS: dict[str, Any] = {
    "print_iter": False,
    "print_header": False,
    "print_info": False,
    "error_on_fail": False,
    "max_iter": 1000,
}

#: Settings of the other QP solvers the step can be built with (references).
QP_OPTIONS: dict[str, dict[str, Any]] = {
    "qpoases": {"printLevel": "none"},
    "ipqp": {
        "print_iter": False,
        "print_header": False,
        "print_info": False,
        "error_on_fail": False,
        "max_iter": 200,
    },
}


def rti_step_function(
    tr: Transcription, name: str = "rti_step", qpsol: str = "qrqp"
) -> ca.Function:
    """``(X0, P, w0, lam0) -> (pedals, w, lam)``: one real-time iteration of ``tr``.

    Parameters of the function
    --------------------------
    X0
        Augmented initial state, scaled (``tr.parameters(X0, P)[:nX]``).
    P
        Stage parameters ``(nP, N + 1)`` (column per stage: ratio, efficiency, grade
        [rad], engine-torque state [N m], reference speed [m/s]).
    w0
        Warm start (scaled decision vector, clipped to the bounds inside).
    lam0
        Warm start of the constraint multipliers (zeros after a cold start).

    Outputs: ``pedals = [throttle, brake]`` to apply (clipped, exclusive), the new
    decision vector ``w`` and multipliers ``lam``.
    """
    N, nX, nU, nP, nh = tr.N, tr.nX, tr.nU, tr.nP, tr.nh
    nV = nX + nU
    n = tr.n_w
    X0 = ca.MX.sym("X0", nX)
    P = ca.MX.sym("P", nP, N + 1)
    w0 = ca.MX.sym("w0", n)
    lam0 = ca.MX.sym("lam0", N * nh)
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
    Xn, h, r, _, JF, Jh, Jr, Jc = tr.stage_jac.map(N)(V[:nX, :], V[nX:, :], P[:, :N])
    XN = w[N * nV :]
    rN, JrN = tr.terminal_jac(XN, P[:, N])
    damp = np.concatenate([np.full(nX, 1e-9), np.full(nU, 1e-9 + tr.problem.step_damping)])
    nz = N * nU
    # condensing: the linearised gaps give dX_{k+1} = Ax_k dX_k + Bu_k dU_k + gap_k with
    # dX_0 = 0 (X_0 fixed), so dV_k = M_k dU + m_k; the QP in dU alone is strictly convex
    # (the inputs' damping and regularisation) and has the same solution as the sparse one
    S, s = ca.MX(nX, nz), ca.MX(nX, 1)
    Hc, gc = ca.MX(nz, nz), ca.MX(nz, 1)
    Ac, lbc, ubc, Xs_new = [], [], [], []
    for k in range(N):
        cols = slice(k * nV, (k + 1) * nV)
        Jk = Jr[:, cols]
        Hk = ca.mtimes(Jk.T, Jk) + ca.DM(np.diag(damp))
        gk = ca.mtimes(Jk.T, r[:, k]) + Jc[:, cols].T
        E = ca.DM.zeros(nU, nz)
        E[:, k * nU : (k + 1) * nU] = ca.DM.eye(nU)
        Mk = ca.vertcat(S, ca.MX(E))
        mk = ca.vertcat(s, ca.MX(nU, 1))
        Hc += ca.mtimes([Mk.T, Hk, Mk])
        gc += ca.mtimes(Mk.T, ca.mtimes(Hk, mk) + gk)
        Jhk = Jh[:, cols]
        Ac.append(ca.mtimes(Jhk, Mk))
        rest = ca.mtimes(Jhk, mk) + h[:, k]
        lbc.append(ca.DM(tr.lbh) - rest)
        ubc.append(ca.DM(tr.ubh) - rest)
        Xs_new.append((S, s))
        JFk = JF[:, cols]
        Xnext = V[:nX, k + 1] if k + 1 < N else XN
        gap = Xn[:, k] - Xnext
        S = ca.mtimes(JFk[:, :nX], S) + ca.mtimes(JFk[:, nX:], ca.MX(E))
        s = ca.mtimes(JFk[:, :nX], s) + gap
    HN = ca.mtimes(JrN.T, JrN) + ca.DM(np.eye(nX) * 1e-9)
    Hc += ca.mtimes([S.T, HN, S])
    gc += ca.mtimes(S.T, ca.mtimes(HN, s) + ca.mtimes(JrN.T, rN))
    Xs_new.append((S, s))
    Hc = 0.5 * (Hc + Hc.T)  # exactly symmetric in floating point
    A = ca.vertcat(*Ac)
    U = V[nX:, :]
    lbu = ca.repmat(ca.DM(tr.lbU), N, 1) - ca.vec(U)
    ubu = ca.repmat(ca.DM(tr.ubU), N, 1) - ca.vec(U)
    qp = ca.conic(
        f"{name}_qp",
        qpsol,
        {"h": ca.Sparsity.dense(nz, nz), "a": ca.Sparsity.dense(N * nh, nz)},
        dict(QRQP_OPTIONS) if qpsol == "qrqp" else QP_OPTIONS.get(qpsol, {}),
    )
    # rows of the constraints scaled to unit norm (their magnitudes differ by orders:
    # pedal rates, engine speed /100, speed band), the multipliers scaled back
    row = 1.0 / ca.fmax(ca.sqrt(ca.sum2(A**2)), 1e-12)
    # the objective scaled to a unit largest curvature (the step is unchanged)
    obj = 1.0 / ca.fmax(ca.mmax(ca.diag(Hc)), 1e-12)
    sol = qp(
        h=ca.densify(obj * Hc),
        g=obj * gc,
        a=ca.densify(row * A),
        lba=row * ca.vertcat(*lbc),
        uba=row * ca.vertcat(*ubc),
        lbx=lbu,
        ubx=ubu,
        lam_a0=obj * lam0 / row,
    )
    lam_out = row * sol["lam_a"] / obj
    dU = sol["x"]
    parts = []
    for k in range(N + 1):
        Sk, sk = Xs_new[k]
        Xk = V[:nX, k] if k < N else XN
        parts.append(Xk + ca.mtimes(Sk, dU) + sk)
        if k < N:
            parts.append(U[:, k] + dU[k * nU : (k + 1) * nU])
    w_new = ca.vertcat(*parts)
    u0 = w_new[tr.u_slice(0).start : tr.u_slice(0).start + 2]
    u0 = ca.fmin(ca.fmax(u0, ca.DM(tr.lbU[:2])), ca.DM(tr.ubU[:2]))
    th, br = u0[0], u0[1]
    both = ca.logic_and(th > 0, br > 0)
    keep_th = th >= br
    pedals = ca.vertcat(
        ca.if_else(ca.logic_and(both, ca.logic_not(keep_th)), 0, th),
        ca.if_else(ca.logic_and(both, keep_th), 0, br),
    )
    return ca.Function(
        name,
        [X0, P, w0, lam0],
        [pedals, w_new, lam_out],
        ["X0", "P", "w0", "lam0"],
        ["pedals", "w", "lam"],
    )


def path_multipliers(tr: Transcription, lam: np.ndarray) -> np.ndarray:
    """The path-constraint part (``N * nh``) of a multiplier vector: the step's ``lam0``
    from either its own output or the sparse RTI's (``N * (nX + nh)``) multipliers."""
    lam = np.asarray(lam, float).ravel()
    if lam.size == tr.N * tr.nh:
        return lam
    return lam.reshape(tr.N, tr.nX + tr.nh)[:, tr.nX :].ravel()


@dataclass
class QrqpRtiStep:
    """The exported step in Python: :func:`rti_step_function` in CasADi's virtual machine.

    ``step(X0_scaled, P (N+1, nP), w0, lam0) -> (pedals, w, lam)``; the arrays are the
    C step's inputs and outputs, number for number.
    """

    tr: Transcription
    function: ca.Function = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.function = rti_step_function(self.tr)

    def step(
        self, X0: np.ndarray, P: np.ndarray, w0: np.ndarray, lam0: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One RTI step (``lam0=None``: zeros, a cold start)."""
        m = self.tr.N * self.tr.nh
        lam = np.zeros(m) if lam0 is None else path_multipliers(self.tr, lam0)
        out = self.function(X0, np.asarray(P, float).T, w0, lam)
        return tuple(np.array(o).ravel() for o in out)  # type: ignore[return-value]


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
    n_lam = tr.N * tr.nh
    sz = {
        "nX": tr.nX,
        "nU": tr.nU,
        "nP": tr.nP,
        "N": tr.N,
        "n_w": tr.n_w,
        "n_lam": n_lam,
        "sz_arg": int(f.sz_arg()),
        "sz_res": int(f.sz_res()),
        "sz_iw": int(f.sz_iw()),
        "sz_w": int(f.sz_w()),
    }
    # work arrays + pointer arrays + the state buffers (plan, multipliers, inputs)
    io_doubles = tr.nX + tr.nP * (tr.N + 1) + 2 * tr.n_w + 2 * n_lam + 2
    sz["static_bytes"] = (
        8 * sz["sz_w"] + 8 * sz["sz_iw"] + 8 * (sz["sz_arg"] + sz["sz_res"]) + 8 * io_doubles
    )
    return sz


_HEADER = """\
/* ptctrl_mpc.h: the throttle MPC's real-time-iteration step, generated by ptctrl
 * (ptctrl export mpc) from CasADi {casadi}. Standalone C99, no allocation, no Python.
 *
 * One step per sample (sample time {dt} s), one function per control-model variant:
 *   ptctrl_mpc_step_open    converter open (slipping)
 *   ptctrl_mpc_step_locked  lock-up clutch locked
 * Each does: linearisation of the stage map at the warm start (Gauss-Newton), the QP
 * (CasADi qrqp, an active-set solver), the update w <- w + dw.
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
 *   lam0[n_lam]   warm start of the constraint multipliers (zeros on a cold start).
 * Outputs:
 *   pedals[2]     throttle [0..1], brake [0..1] to apply (clipped, never both > 0)
 *   w[n_w]        the new iterate (the next sample's warm start, shifted)
 *   lam[n_lam]    its multipliers
 * Return value: 0 on success, nonzero when the QP solver (qrqp) failed (e.g. its
 * iteration limit): then apply a fallback (the previous plan shifted). Cold multipliers
 * (zeros) are the robust warm start with qrqp; HPIPM's multipliers often make it stall.
 *
 * Memory: every buffer is static in ptctrl_mpc.c, sized by the generated function's
 * sz_arg/sz_res/sz_iw/sz_w; PTCTRL_MPC_<V>_STATIC_BYTES is their total.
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
/* Static memory of all buffers of both steps [bytes]. */
long ptctrl_mpc_static_bytes(void);

#endif
"""

_WRAPPER = """\
/* ptctrl_mpc.c: static work arrays and the step entry points (no malloc). */
#include "ptctrl_mpc.h"
#include "rti_open.h"
#include "rti_locked.h"

{statics}
long ptctrl_mpc_static_bytes(void) {{ return {total}L; }}
"""

_STATIC = """\
static const casadi_real* arg_{v}[{sz_arg}];
static casadi_real* res_{v}[{sz_res}];
static casadi_int iw_{v}[{sz_iw1}];
static casadi_real w_{v}[{sz_w1}];

int ptctrl_mpc_step_{v}(const double* X0, const double* P, const double* w0,
                        const double* lam0, double* pedals, double* w, double* lam) {{
  arg_{v}[0] = X0; arg_{v}[1] = P; arg_{v}[2] = w0; arg_{v}[3] = lam0;
  res_{v}[0] = pedals; res_{v}[1] = w; res_{v}[2] = lam;
  return rti_{v}(arg_{v}, res_{v}, iw_{v}, w_{v}, 0);
}}
"""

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


def export_mpc(
    out: str | Path,
    *,
    controller: str = "throttle-mpc",
    params: Mapping[str, float] | None = None,
    problem: MpcProblem | None = None,
) -> MpcExport:
    """Write the throttle MPC's RTI step as standalone C into ``out``.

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
        f = rti_step_function(tr, f"rti_{v}")
        cg = ca.CodeGenerator(f"rti_{v}.c", {"with_header": True, "casadi_int": "long long int"})
        cg.add(f)
        cg.generate(str(out) + "/")
        files += [f"rti_{v}.c", f"rti_{v}.h"]
        sz = _sizes(f, tr)
        sizes[v] = sz
        V = v.upper()
        defines.append(f"/* variant {v} */")
        for key in ("nX", "nU", "nP", "N", "n_w", "n_lam", "sz_arg", "sz_res", "sz_iw", "sz_w"):
            defines.append(f"#define PTCTRL_MPC_{V}_{key.upper()} {sz[key]}")
        defines.append(f"#define PTCTRL_MPC_{V}_NP_TOTAL {tr.nP * (tr.N + 1)}")
        defines.append(f"#define PTCTRL_MPC_{V}_STATIC_BYTES {sz['static_bytes']}L")
        scale = ", ".join(f"{s:.17g}" for s in tr.scale)
        defines.append(f"#define PTCTRL_MPC_{V}_SCALE {{{scale}}}")
        names = [*tr.model.x_names, "throttle_prev", "brake_prev", "v_prev"]
        defines.append(f'#define PTCTRL_MPC_{V}_STATES "{" ".join(names)}"')
        defines.append("")
        statics.append(
            _STATIC.format(
                v=v,
                sz_arg=sz["sz_arg"],
                sz_res=sz["sz_res"],
                sz_iw1=max(sz["sz_iw"], 1),
                sz_w1=max(sz["sz_w"], 1),
            )
        )
    total = sum(s["static_bytes"] for s in sizes.values())
    header = _HEADER.format(
        casadi=ca.__version__, dt=repr(problem.sample_time), defines="\n".join(defines)
    )
    (out / "ptctrl_mpc.h").write_text(header)
    (out / "ptctrl_mpc.c").write_text(_WRAPPER.format(statics="\n".join(statics), total=total))
    (out / "main.c").write_text(_HARNESS)
    files += ["ptctrl_mpc.h", "ptctrl_mpc.c", "main.c"]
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
