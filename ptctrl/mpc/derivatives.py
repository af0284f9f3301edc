"""Compiled, stage-wise derivatives of the transcribed NLP for ``ca.nlpsol``.

CasADi would differentiate the whole MX graph of the NLP and evaluate the derivatives
(through RK4 over the mean-value engine) in its virtual machine: seconds per IPOPT solve.
Here the derivatives are formed per stage — the gradient and constraint Jacobian from one
compiled stage-Jacobian function, the exact Hessian of the Lagrangian from a compiled
stage-Hessian function — each evaluated for all stages in one mapped call, and assembled
into the NLP's sparse matrices through index lists computed once. The NLP solvers take
them as their ``grad_f``, ``jac_g`` and ``hess_lag`` options: IPOPT the upper triangle
of the Hessian, ``sqpmethod`` (which asserts a symmetric sparsity) the whole matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ptctrl.cache import shared_library_function
from ptctrl.mpc.transcription import Transcription

__all__ = ["NlpDerivatives", "nlp_derivatives", "structure"]


@dataclass(frozen=True)
class Structure:
    """Sparsity of the NLP's Hessian and constraint Jacobian, and where each structural
    nonzero comes from in the flat vector of stage blocks."""

    H: ca.Sparsity
    H_src: np.ndarray
    H_diag: np.ndarray
    H_triu: ca.Sparsity
    H_triu_src: np.ndarray
    A: ca.Sparsity
    A_src: np.ndarray


def structure(tr: Transcription) -> Structure:
    """Block sparsity of the OCP: ``H`` block-diagonal over ``[X_k; U_k]`` (and ``X_N``),
    ``A`` with rows ``[gap_k; h_k]`` per stage.

    Sources: ``H`` nonzeros index ``[vec(H_0) … vec(H_{N−1}), vec(H_N)]`` (row-major
    blocks); ``A`` nonzeros index ``[JF (nX × N·nV) row-major, Jh row-major, −1]``.
    """
    N, nX, nU, nh = tr.N, tr.nX, tr.nU, tr.nh
    nV = nX + nU
    n, m = tr.n_w, N * (nX + nh)
    Hsrc = -np.ones((n, n), int)
    Asrc = -np.ones((m, n), int)
    nJF = N * nX * nV
    for k in range(N):
        v = np.arange(k * nV, (k + 1) * nV)
        Hsrc[np.ix_(v, v)] = k * nV * nV + np.arange(nV * nV).reshape(nV, nV)
        rows = np.arange(k * (nX + nh), k * (nX + nh) + nX)
        Asrc[np.ix_(rows, v)] = np.arange(nX)[:, None] * N * nV + k * nV + np.arange(nV)
        nxt = np.arange(tr.x_slice(k + 1).start, tr.x_slice(k + 1).stop)
        Asrc[rows, nxt] = nJF + N * nh * nV  # the constant -1 of -X_{k+1}
        hrows = np.arange(k * (nX + nh) + nX, (k + 1) * (nX + nh))
        Asrc[np.ix_(hrows, v)] = nJF + np.arange(nh)[:, None] * N * nV + k * nV + np.arange(nV)
    xN = np.arange(tr.x_slice(N).start, tr.x_slice(N).stop)
    Hsrc[np.ix_(xN, xN)] = N * nV * nV + np.arange(nX * nX).reshape(nX, nX)
    H = ca.Sparsity.triplet(n, n, *map(list, np.nonzero(Hsrc >= 0)))
    A = ca.Sparsity.triplet(m, n, *map(list, np.nonzero(Asrc >= 0)))
    hr, hc = (np.array(i) for i in H.get_triplet())
    triu = np.triu(Hsrc >= 0)
    H_triu = ca.Sparsity.triplet(n, n, *map(list, np.nonzero(triu)))
    tr_r, tr_c = (np.array(i) for i in H_triu.get_triplet())
    ar, ac = (np.array(i) for i in A.get_triplet())
    return Structure(H, Hsrc[hr, hc], hr == hc, H_triu, Hsrc[tr_r, tr_c], A, Asrc[ar, ac])


@dataclass(frozen=True)
class NlpDerivatives:
    """``grad_f(x, p) -> (f, grad)``, ``jac_g(x, p) -> (g, J)``,
    ``hess_lag(x, p, lam_f, lam_g) -> triu(H)`` and ``hess_lag_full(…) -> H`` (both
    triangles, the same values) as MX Functions over compiled stage maps."""

    grad_f: ca.Function
    jac_g: ca.Function
    hess_lag: ca.Function
    hess_lag_full: ca.Function


def _stage_hessian(tr: Transcription) -> ca.Function:
    """``(X, U, P, lam_f, mu) -> ∇²_V L_k`` with ``mu`` the stage's gap and path multipliers."""
    nX, nU, nP, nh = tr.nX, tr.nU, tr.nP, tr.nh
    X, U, P = ca.SX.sym("X", nX), ca.SX.sym("U", nU), ca.SX.sym("P", nP)
    lam_f, mu = ca.SX.sym("lam_f"), ca.SX.sym("mu", nX + nh)
    Xn, h, r, c = tr.stage(X, U, P)
    lag = lam_f * (0.5 * ca.sumsqr(r) + c) + ca.dot(mu, ca.vertcat(Xn, h))
    V = ca.vertcat(X, U)
    Hk, _ = ca.hessian(lag, V)
    return ca.Function("stage_hess", [X, U, P, lam_f, mu], [ca.densify(Hk)])


def nlp_derivatives(tr: Transcription, *, jit: bool = True) -> NlpDerivatives:
    """The compiled derivative functions of ``tr.nlp`` for ``nlpsol``'s options."""
    st = structure(tr)
    N, nX, nU, nh = tr.N, tr.nX, tr.nU, tr.nh
    nV = nX + nU
    comp = shared_library_function if jit else (lambda f: f)
    jac = comp(tr.stage_jac).map(N)
    term = comp(tr.terminal_jac)
    hess = comp(_stage_hessian(tr)).map(N)
    x, p = ca.MX.sym("x", tr.n_w), ca.MX.sym("p", tr.nlp["p"].numel())
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", N * (nX + nh))
    V = ca.reshape(x[: N * nV], nV, N)
    P = ca.reshape(p[nX:], tr.nP, N + 1)
    xN = x[tr.x_slice(N).start : tr.x_slice(N).stop]
    Xn, h, r, c, JF, Jh, Jr, Jc = jac(V[:nX, :], V[nX:, :], P[:, :N])
    rN, JrN = term(xN, P[:, N])
    f = 0.5 * (ca.sumsqr(r) + ca.sumsqr(rN)) + ca.sum2(c)
    # gradient per stage: J_rᵀ r + J_cᵀ (columns of the mapped Jacobians are stage blocks)
    grads = [
        ca.mtimes(Jr[:, k * nV : (k + 1) * nV].T, r[:, k]) + Jc[:, k * nV : (k + 1) * nV].T
        for k in range(N)
    ]
    # dense: CasADi's IPOPT interface copies a sparse gradient into IPOPT's dense array
    # without zeroing the structural zeros, which then hold leftover memory (the same
    # solve gave different iterates from run to run)
    grad = ca.densify(ca.vertcat(*grads, ca.mtimes(JrN.T, rN)))
    X_next = ca.reshape(ca.vertcat(x[nV:], ca.MX.zeros(nU)), nV, N)[:nX, :]
    g = ca.vec(ca.vertcat(Xn - X_next, h))
    A_vals = ca.vertcat(ca.vec(JF.T), ca.vec(Jh.T), -1.0)
    J = ca.MX(st.A, A_vals[list(st.A_src)])
    Mu = ca.reshape(lam_g, nX + nh, N)
    Hk = hess(V[:nX, :], V[nX:, :], P[:, :N], lam_f, Mu)
    HN = lam_f * ca.mtimes(JrN.T, JrN)
    # Hk is (nV, N*nV): block k in columns; row-major flattening of each block
    H_vals = ca.vertcat(*[ca.vec(Hk[:, k * nV : (k + 1) * nV].T) for k in range(N)], ca.vec(HN.T))
    H = ca.MX(st.H_triu, H_vals[list(st.H_triu_src)])
    H_full = ca.MX(st.H, H_vals[list(st.H_src)])
    lag_in, lag_names = [x, p, lam_f, lam_g], ["x", "p", "lam_f", "lam_g"]
    return NlpDerivatives(
        grad_f=ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        jac_g=ca.Function("jac_g", [x, p], [g, J], ["x", "p"], ["g", "jac_g_x"]),
        hess_lag=ca.Function("hess_lag", lag_in, [H], lag_names, ["triu_hess_gamma_x_x"]),
        hess_lag_full=ca.Function("hess_lag", lag_in, [H_full], lag_names, ["hess_gamma_x_x"]),
    )
