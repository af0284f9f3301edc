"""Solvers of the transcribed MPC problem, interchangeable behind one ``solve`` call.

``ipopt``
    Interior point on the full NLP (exact Hessian): the reference.
``sqp-qpoases``
    CasADi's ``sqpmethod`` (exact Hessian, negative eigenvalues of its diagonal blocks
    clipped, line search) with qpOASES.
``fatrop``
    Structure-exploiting interior point for OCPs (detects the stage structure).
``rti-qpoases``, ``rti-osqp``, ``rti-hpipm``, ``rti-daqp``
    Real-time iteration: **one** generalised Gauss–Newton SQP step per sample from the
    shifted previous solution, on a QP whose data come from one compiled function
    (residual Jacobians, constraint Jacobian, gradients at the guess).
``sqp-gn-<qp>``
    The same Gauss–Newton step iterated to convergence (a reference with RTI's QP).

Every solver returns a :class:`SolveResult`; none raises on a failed solve (the
controller decides what to do with ``success=False``).

There is no ``sqpmethod`` with OSQP (CasADi 3.8): its steps reach the optimum, but the
multipliers of OSQP's QPs jitter from step to step at the converged point (the dual
infeasibility of the NLP jumps between ~1e-7 and ~2), so ``sqpmethod`` stops with
"search direction too small" or at its iteration limit in about a third of the closed
loop's solves, at ~3 s a solve. OSQP is still available in the real-time iteration
(``rti-osqp``), whose Gauss–Newton step needs no converged multipliers.
"""

from __future__ import annotations

import contextlib
import io
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.buffered import BufferedFunction
from ptctrl.cache import shared_library_function
from ptctrl.errors import PtctrlError
from ptctrl.mpc.derivatives import nlp_derivatives, structure
from ptctrl.mpc.transcription import Transcription
from ptctrl.progress import check_interrupt

__all__ = ["SOLVERS", "MpcSolver", "SolveResult", "make_solver"]


@dataclass(frozen=True)
class SolveResult:
    """Outcome of one solve.

    Attributes
    ----------
    w
        Decision vector (the last iterate, also on failure).
    cost
        NLP cost at ``w`` (the true nonlinear cost, for comparisons).
    success
        Converged (NLP solvers) or QP solved (RTI).
    status
        Solver's return status.
    iterations
        Iterations (SQP steps) taken.
    solve_time_s
        Wall time of the solve [s].
    lam_g
        Constraint multipliers (warm start of the next solve), if any.
    """

    w: np.ndarray
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    lam_g: np.ndarray | None = None


class MpcSolver:
    """Base: the cost function and the bounds shared by every solver."""

    name = "base"

    def __init__(self, tr: Transcription) -> None:
        self.tr = tr
        nlp = tr.nlp
        self._cost = ca.Function("cost", [nlp["x"], nlp["p"]], [nlp["f"]])
        self._constraints = ca.Function("constraints", [nlp["x"], nlp["p"]], [nlp["g"]])

    def cost(self, w: np.ndarray, p: np.ndarray) -> float:
        """NLP cost at ``w``."""
        return float(self._cost(w, p))

    def infeasibility(self, w: np.ndarray, p: np.ndarray) -> float:
        """Largest violation of the NLP's constraints and bounds at ``w``."""
        g = np.array(self._constraints(w, p)).ravel()
        tr = self.tr
        lbw, ubw = tr.bounds(p)
        viol = np.maximum(tr.lbg - g, 0) + np.maximum(g - tr.ubg, 0)
        vw = np.maximum(lbw - w, 0) + np.maximum(w - ubw, 0)
        return float(max(np.max(viol), np.max(vw)))

    def solve(self, w0: np.ndarray, p: np.ndarray, lam_g0: np.ndarray | None = None) -> SolveResult:
        raise NotImplementedError


#: Which plug-ins take which user derivatives (CasADi 3.8), option -> field of
#: :class:`~ptctrl.mpc.derivatives.NlpDerivatives`: FATROP none, ``sqpmethod`` only the
#: Hessian, and the whole of it (it asserts a symmetric sparsity; IPOPT takes the upper
#: triangle); the rest CasADi derives (and evaluates in its virtual machine).
_USER_DERIVATIVES = {
    "ipopt": {"grad_f": "grad_f", "jac_g": "jac_g", "hess_lag": "hess_lag"},
    "sqpmethod": {"hess_lag": "hess_lag_full"},
}


def _stdout_silenced(silence: bool = True) -> contextlib.AbstractContextManager[Any]:
    """Python's ``sys.stdout`` swallowed while the block runs (when ``silence``).

    qpOASES prints its copyright banner whenever CasADi constructs one of its QP objects,
    before CasADi passes ``printLevel`` on; CasADi routes it to ``sys.stdout``, where it
    would land in the middle of ``--json`` output.
    """
    return contextlib.redirect_stdout(io.StringIO()) if silence else contextlib.nullcontext()


class NlpSolver(MpcSolver):
    """``ca.nlpsol`` on the whole NLP (IPOPT, sqpmethod, FATROP).

    ``flip_gaps`` poses the gap constraints as ``X_{k+1} − F(X_k, U_k)`` (the form
    FATROP's structure detection requires) instead of the transcription's
    ``F(X_k, U_k) − X_{k+1}``; their multipliers change sign in and out.
    """

    def __init__(
        self,
        tr: Transcription,
        plugin: str,
        opts: dict[str, Any],
        *,
        jit: bool = True,
        flip_gaps: bool = False,
    ) -> None:
        super().__init__(tr)
        self.name = plugin
        #: the plugin's settings as given (tolerances, iterations, warm start), without the
        #: derivative functions: what a peer tool solving the same problem is given too
        self.options: dict[str, Any] = dict(opts)
        d = nlp_derivatives(tr, jit=jit)
        accepted = _USER_DERIVATIVES.get(plugin, {})
        opts = {**{k: getattr(d, field) for k, field in accepted.items()}, **opts}
        nlp, self._lbg, self._ubg = tr.nlp, tr.lbg, tr.ubg
        self._sign: np.ndarray | None = None
        if flip_gaps:
            sign = np.tile(np.concatenate([-np.ones(tr.nX), np.ones(tr.nh)]), tr.N)
            nlp = {**nlp, "g": ca.DM(sign) * nlp["g"]}
            self._lbg = np.where(sign < 0, -tr.ubg, tr.lbg)
            self._ubg = np.where(sign < 0, -tr.lbg, tr.ubg)
            self._sign = sign
        with _stdout_silenced(opts.get("qpsol") == "qpoases"):
            self.solver = ca.nlpsol("mpc", plugin, nlp, opts)

    def solve(self, w0: np.ndarray, p: np.ndarray, lam_g0: np.ndarray | None = None) -> SolveResult:
        tr = self.tr
        lbw, ubw = tr.bounds(p)
        args: dict[str, Any] = {
            "x0": np.clip(w0, lbw, ubw),
            "p": p,
            "lbx": lbw,
            "ubx": ubw,
            "lbg": self._lbg,
            "ubg": self._ubg,
        }
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0 if self._sign is None else self._sign * lam_g0
        t0 = time.perf_counter()
        try:
            sol = self.solver(**args)
        except RuntimeError as exc:  # evaluation errors (NaN) surface as exceptions
            check_interrupt()
            return SolveResult(
                np.asarray(w0, float), np.inf, False, f"error: {exc}", 0, time.perf_counter() - t0
            )
        # IPOPT stops on Ctrl-C ("User_Requested_Stop") and returns: stop here instead
        check_interrupt()
        elapsed = time.perf_counter() - t0
        try:
            stats = self.solver.stats()
        except RuntimeError:
            # sqpmethod leaves its return status unset when a QP fails (error_on_fail
            # off), and stats() then raises
            stats = {"success": False, "return_status": "QP failed"}
        w = np.array(sol["x"]).ravel()
        iters = int(
            stats.get(
                "iter_count",
                stats.get("iterations", {}).get("iter", [0])[-1]
                if isinstance(stats.get("iterations"), dict)
                else 0,
            )
        )
        lam_g = np.array(sol["lam_g"]).ravel()
        return SolveResult(
            w,
            float(sol["f"]),
            bool(stats.get("success", False)) and bool(np.all(np.isfinite(w))),
            str(stats.get("return_status", "")),
            iters,
            elapsed,
            lam_g if self._sign is None else self._sign * lam_g,
        )


class RtiSolver(MpcSolver):
    """Generalised Gauss–Newton SQP with a QP back-end: one step (RTI) or to convergence.

    The QP data come from one mapped call of the (compiled) stage Jacobian function:
    the Gauss–Newton Hessian ``JᵣᵀJᵣ`` per stage (positive semi-definite, plus a tiny
    diagonal), the gradient ``Jᵣᵀr + ∇c`` (fuel, brake and linear slack enter through
    their gradient), the gap and path constraints and their Jacobians. The QP keeps the
    OCP block structure that HPIPM exploits; qpOASES solves it dense, OSQP sparse.
    """

    def __init__(
        self,
        tr: Transcription,
        qp: str,
        *,
        iterations: int = 1,
        tol: float = 1e-6,
        qp_opts: dict[str, Any] | None = None,
        jit: bool = True,
        step_damping: float = 0.0,
    ) -> None:
        super().__init__(tr)
        if not (np.isfinite(step_damping) and step_damping >= 0.0):
            raise PtctrlError(f"step_damping must be >= 0, not {step_damping!r}")
        self.name = f"rti-{qp}" if iterations == 1 else f"sqp-gn-{qp}"
        self.iterations, self.tol = iterations, tol
        self.step_damping = float(step_damping)
        #: Evaluate the NLP cost at the new iterate (costs a stage-function call); when
        #: False, :attr:`SolveResult.cost` is the cost at the linearisation point.
        self.report_cost = iterations != 1
        N, nX, nU, nh = tr.N, tr.nX, tr.nU, tr.nh
        stage_jac = shared_library_function(tr.stage_jac) if jit else tr.stage_jac
        self._jac = stage_jac.map(N)
        # the same function on numpy memory: no DM conversion of its 3 inputs and 8
        # outputs (about a fifth of a real-time iteration's CPU time)
        self._jac_buffered = BufferedFunction(self._jac)
        self._jac_shapes = [self._jac.size_out(j) for j in range(self._jac.n_out())]
        self._term = shared_library_function(tr.terminal_jac) if jit else tr.terminal_jac
        stage = shared_library_function(tr.stage) if jit else tr.stage
        self._stage = stage.map(N)
        st = structure(tr)
        self._H_sp, self._A_sp = st.H, st.A
        self._H_src, self._A_src, self._H_diag = st.H_src, st.A_src, st.H_diag
        is_input = np.zeros(tr.n_w, bool)
        for k in range(N):
            is_input[tr.u_slice(k)] = True
        rows = np.array(self._H_sp.get_triplet()[0])
        self._H_input_diag = self._H_diag & is_input[rows]
        opts = dict(qp_opts or {})
        if qp == "hpipm":
            opts.update({"N": N, "nx": [nX] * (N + 1), "nu": [nU] * N + [0], "ng": [nh] * N + [0]})
        with _stdout_silenced(qp == "qpoases"):
            self.qp = ca.conic("qp", qp, {"h": self._H_sp, "a": self._A_sp}, opts)

    def _qp_data(
        self, w: np.ndarray, p: np.ndarray
    ) -> tuple[ca.DM, np.ndarray, ca.DM, np.ndarray, float]:
        """QP data at ``w``: Hessian and constraint Jacobian (sparse), gradient, constraint
        values, and the NLP cost at ``w``."""
        tr = self.tr
        N, nX, nU = tr.N, tr.nX, tr.nU
        nV = nX + nU
        V = w[: N * nV].reshape(N, nV).T
        P = tr.stage_parameters(p)
        flat = self._jac_buffered(
            V[:nX].ravel(order="F"),
            V[nX:].ravel(order="F"),
            P[:N].ravel(),  # P[:N].T, F
        )
        Xn, h, r, c, JF, Jh, Jr, Jc = (
            o.reshape(shape, order="F") for o, shape in zip(flat, self._jac_shapes, strict=True)
        )
        rN, JrN = (np.array(o) for o in self._term(w[tr.x_slice(N)], P[N]))
        Jr3 = Jr.reshape(Jr.shape[0], N, nV)
        HB = np.einsum("rki,rkj->kij", Jr3, Jr3)
        HN = JrN.T @ JrN
        Hval = np.concatenate([HB.ravel(), HN.ravel()])[self._H_src]
        Hval[self._H_diag] += 1e-9
        Hval[self._H_input_diag] += self.step_damping
        grad = np.empty(tr.n_w)
        grad[: N * nV] = (np.einsum("rki,rk->ki", Jr3, r) + Jc.reshape(N, nV)).ravel()
        grad[tr.x_slice(N)] = JrN.T @ rN.ravel()
        Aval = np.concatenate([JF.ravel(), Jh.ravel(), [-1.0]])[self._A_src]
        Xnext = w[nV : N * nV + nX].reshape(-1)
        Xw = np.concatenate([Xnext, np.zeros(nU)]).reshape(N, nV)[:, :nX].T
        g = np.concatenate([Xn - Xw, h], axis=0).T.ravel()
        cost = 0.5 * float(np.sum(r**2) + np.sum(rN**2)) + float(np.sum(c))
        return ca.DM(self._H_sp, Hval), grad, ca.DM(self._A_sp, Aval), g, cost

    def stage_cost(self, w: np.ndarray, p: np.ndarray) -> float:
        """NLP cost at ``w`` from the compiled stage function (same value as :meth:`cost`)."""
        tr = self.tr
        N, nX, nU = tr.N, tr.nX, tr.nU
        V = w[: N * (nX + nU)].reshape(N, nX + nU).T
        P = tr.stage_parameters(p)
        _, _, r, c = (np.array(o) for o in self._stage(V[:nX], V[nX:], P[:N].T))
        rN = np.array(tr.terminal(w[tr.x_slice(N)], P[N]))
        return 0.5 * float(np.sum(r**2) + np.sum(rN**2)) + float(np.sum(c))

    def solve(self, w0: np.ndarray, p: np.ndarray, lam_g0: np.ndarray | None = None) -> SolveResult:
        tr = self.tr
        t0 = time.perf_counter()
        lbw, ubw = tr.bounds(p, ranges=False)
        w = np.clip(np.asarray(w0, float), lbw, ubw)
        status, ok, it, cost = "iteration limit 0", False, 0, np.inf
        lam = lam_g0
        for it in range(1, self.iterations + 1):  # noqa: B007
            H, grad, A, g, cost = self._qp_data(w, p)
            if not (np.all(np.isfinite(g)) and np.all(np.isfinite(grad))):
                status, ok = "model evaluation gave NaN", False
                break
            args: dict[str, Any] = {
                "h": H,
                "g": grad,
                "a": A,
                "lba": tr.lbg - g,
                "uba": tr.ubg - g,
                "lbx": lbw - w,
                "ubx": ubw - w,
            }
            if lam is not None and len(lam) == len(g):
                args["lam_a0"] = lam
            try:
                sol = self.qp(**args)
            except RuntimeError as exc:
                status, ok = f"error: {exc}", False
                break
            stats = self.qp.stats()
            ok = bool(stats.get("success", False))
            status = str(stats.get("return_status", ""))
            dw = np.array(sol["x"]).ravel()
            if not ok or not np.all(np.isfinite(dw)):
                ok = False
                break
            w = w + dw
            lam = np.array(sol["lam_a"]).ravel()
            if self.iterations > 1 and np.max(np.abs(dw)) < self.tol * (1 + np.max(np.abs(w))):
                break
        elapsed = time.perf_counter() - t0
        if not ok:
            cost = np.inf
        elif self.report_cost:
            cost = self.stage_cost(w, p)
        return SolveResult(w, cost, ok, status, it if ok else 0, elapsed, lam)


def _ipopt(tr: Transcription, max_iter: int, tol: float, extra: dict[str, Any]) -> MpcSolver:
    jit = bool(extra.pop("jit", True))
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.sb": "yes",
        "ipopt.warm_start_init_point": "yes",
        "ipopt.mu_init": 1e-3,
        "ipopt.acceptable_tol": 1e-4,
        "ipopt.acceptable_iter": 3,
        **extra,
    }
    return NlpSolver(tr, "ipopt", opts, jit=jit)


def _sqp(qp: str) -> Callable[[Transcription, int, float, dict[str, Any]], MpcSolver]:
    def make(tr: Transcription, max_iter: int, tol: float, extra: dict[str, Any]) -> MpcSolver:
        jit = bool(extra.pop("jit", True))
        opts = {
            "qpsol": qp,
            "qpsol_options": {**_SQP_QP_OPTIONS.get(qp, {}), "error_on_fail": False},
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "print_time": False,
            "max_iter": max_iter,
            "tol_pr": tol,
            "tol_du": tol,
            "error_on_fail": False,
            # The exact Hessian is indefinite (smallest eigenvalue ~ -1 against ~4e4):
            # 'regularize' adds its Gershgorin bound (~6e3) to the diagonal, which
            # shrinks every step to ~1e-4 and no solve converges in 50 iterations;
            # clipping the negative eigenvalues of each diagonal block keeps the Newton
            # step elsewhere. CasADi's default of 50 iterations of that
            # eigendecomposition does not converge on these blocks (the solve then
            # stops with its QP unsolved).
            "convexify_strategy": "eigen-clip",
            "max_iter_eig": 100_000,
            **extra,
        }
        return NlpSolver(tr, "sqpmethod", opts, jit=jit)

    return make


#: QP options of the SQP methods.
_SQP_QP_OPTIONS: dict[str, dict[str, Any]] = {"qpoases": {"printLevel": "none"}}


def _fatrop(tr: Transcription, max_iter: int, tol: float, extra: dict[str, Any]) -> MpcSolver:
    jit = bool(extra.pop("jit", True))
    opts = {
        "structure_detection": "auto",
        # which constraints are equalities (the gaps; FATROP's 'auto' detection needs it)
        "equality": [bool(e) for e in tr.lbg == tr.ubg],
        "print_time": False,
        "fatrop.print_level": 0,
        "fatrop.max_iter": max_iter,
        "fatrop.tol": tol,
        "fatrop.mu_init": 1e-3,
        "error_on_fail": False,
        **extra,
    }
    return NlpSolver(tr, "fatrop", opts, jit=jit, flip_gaps=True)


def _qp_options(qp: str) -> dict[str, Any]:
    if qp == "qpoases":
        return {"printLevel": "none", "error_on_fail": False, "sparse": False}
    if qp == "osqp":
        return {
            "osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polish": True},
            "error_on_fail": False,
            "warm_start_primal": True,
        }
    if qp == "hpipm":
        # the variables are scaled to O(1): HPIPM's default stand-in for infinity (1e8)
        # ruins its interior-point iterations, 1e4 is as good as infinite here
        return {"error_on_fail": False, "inf": 1e4, "hpipm": {"mode": "speed", "iter_max": 50}}
    return {"error_on_fail": False}


def _rti(qp: str, iterations: int) -> Callable[..., MpcSolver]:
    """``iterations`` SQP steps (1: RTI); 0 means up to ``max_iter`` (to convergence)."""

    def make(tr: Transcription, max_iter: int, tol: float, extra: dict[str, Any]) -> MpcSolver:
        n = min(iterations, max_iter) if iterations else max_iter
        return RtiSolver(
            tr,
            qp,
            iterations=max(n, 0),
            tol=tol,
            qp_opts={**_qp_options(qp), **extra.get("qp", {})},
            jit=bool(extra.get("jit", True)),
            step_damping=tr.problem.step_damping,
        )

    return make


#: Solver name -> factory ``(transcription, max_iter, tol, extra options) -> MpcSolver``.
SOLVERS: dict[str, Callable[..., MpcSolver]] = {
    "ipopt": _ipopt,
    "sqp-qpoases": _sqp("qpoases"),
    "fatrop": _fatrop,
    **{f"rti-{qp}": _rti(qp, 1) for qp in ("qpoases", "osqp", "hpipm", "daqp")},
    **{f"sqp-gn-{qp}": _rti(qp, 0) for qp in ("qpoases", "hpipm")},
}


def make_solver(tr: Transcription, name: str | None = None) -> MpcSolver:
    """The solver ``name`` (default ``tr.problem.solver``) for the transcription ``tr``."""
    problem = tr.problem
    name = name or problem.solver
    if name not in SOLVERS:
        raise PtctrlError(f"unknown MPC solver '{name}'; known: {', '.join(SOLVERS)}")
    if name == "fatrop" and not ca.has_nlpsol("fatrop"):
        raise PtctrlError("FATROP is not available in this CasADi build")
    return SOLVERS[name](tr, problem.max_iter, problem.tolerance, dict(problem.solver_options))
