"""A small dense primal-dual interior-point QP solver: the reference of the exported C.

Solves ::

    min_x  ½ xᵀH x + gᵀx    s.t.  lba ≤ A x ≤ uba,   lbx ≤ x ≤ ubx

(``H`` symmetric positive definite; bounds beyond ``±1e20`` are absent) by Mehrotra's
predictor–corrector on the slack form: every finite side of a row or bound is an
inequality ``s = ±(c_iᵀx − b_i) ≥ 0`` with a multiplier ``z ≥ 0``; each iteration
factorises the normal matrix ``K = H + Aᵀdiag(W_a)A + diag(W_x)`` (``W = z/s`` of both
sides summed) once by Cholesky and solves it twice (predictor, corrector). One step
length for primal and dual, fraction to the boundary 0.995, a cold start (``x = 0``,
``s = max(residual, 1)``, ``z = 1``), a fixed iteration cap.

This is, line for line, the algorithm of ``templates/ptctrl_qp.c``, which
:mod:`ptctrl.export.mpc_c` ships with the exported MPC: the C exploits the zeros of
``A`` and of the Cholesky factor (the same arithmetic, fewer operations), NumPy uses dense
products. :data:`MAX_ITER`, :data:`TOL` and :data:`TOL_MU` are written into the exported
header, so the two solvers stop by the same rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["INF", "MAX_ITER", "TOL", "TOL_MU", "DenseQpResult", "solve_dense_qp"]

#: Bounds at or beyond this magnitude are absent.
INF = 1e20
#: Iteration cap (the C returns nonzero when it is reached unconverged).
MAX_ITER = 50
#: Convergence, relative to the gradient's scale ``G = max(max |g|, TOL)``: max |dual
#: residual| at most ``TOL · max(G, D)`` with ``D`` the size of the terms it sums
#: (``max_j (|H||x| + |C|ᵀ|λ| + |g|)_j``, its rounding floor), max |primal residual| at most
#: ``TOL · (1 + max |finite bound|)``, mean complementarity ``sᵀz / n_c`` at most
#: ``TOL_MU · G``. Relative to ``G`` because the MPC's QP can be ill-conditioned (smallest
#: curvature 1e-10 of the largest) with a small gradient, where absolute tolerances left
#: the step 2.6e-3 off rti-hpipm's; the complementarity is the tight one (weakly active
#: rows carry tiny multipliers, and a row's distance ``s ≈ μ / z`` limits the accuracy).
#: ``D`` keeps the dual test achievable: on steps with a tiny gradient (``max |g|`` ~1e-8,
#: curvature down to 1e-14 of the largest) ``TOL · G`` was below the rounding of the
#: residual, and the iterates wandered along a flat direction until :data:`MAX_ITER`
#: (5 of 1034 recorded UDDS steps; with ``D`` all converge, in at most 23 iterations).
TOL = 1e-12
#: Convergence: mean complementarity, relative to ``G`` (see :data:`TOL`).
TOL_MU = 1e-13
#: Fraction to the boundary of the step length.
TAU = 0.995


@dataclass(frozen=True)
class DenseQpResult:
    """Solution of :func:`solve_dense_qp`.

    Attributes
    ----------
    x
        Primal solution.
    lam_a, lam_x
        Multipliers of the rows and of the bounds, CasADi's sign convention (positive at
        an active upper side, negative at an active lower side).
    iterations
        Iterations taken.
    converged
        Whether :data:`TOL` was met within :data:`MAX_ITER`.
    """

    x: np.ndarray
    lam_a: np.ndarray
    lam_x: np.ndarray
    iterations: int
    converged: bool


@dataclass(frozen=True)
class _Iterate:
    """One iteration's data: the Newton direction and the step to the boundary."""

    A: np.ndarray
    Lc: np.ndarray
    rd: np.ndarray
    rp_l: np.ndarray
    rp_u: np.ndarray
    s_l: np.ndarray
    s_u: np.ndarray
    z_l: np.ndarray
    z_u: np.ndarray
    has_lo: np.ndarray
    has_hi: np.ndarray

    def direction(self, rc_l: np.ndarray, rc_u: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(dx, ds_l, ds_u, dz_l, dz_u)`` for complementarity right-hand sides."""
        m = self.A.shape[0]
        q = (rc_l + self.z_l * self.rp_l) / self.s_l - (rc_u + self.z_u * self.rp_u) / self.s_u
        rhs = -self.rd - (self.A.T @ q[:m] + q[m:])
        dx = np.linalg.solve(self.Lc.T, np.linalg.solve(self.Lc, rhs))
        dv = np.concatenate([self.A @ dx, dx])
        ds_l = np.where(self.has_lo, dv + self.rp_l, 0.0)
        ds_u = np.where(self.has_hi, -dv + self.rp_u, 0.0)
        dz_l = np.where(self.has_lo, -(rc_l + self.z_l * ds_l) / self.s_l, 0.0)
        dz_u = np.where(self.has_hi, -(rc_u + self.z_u * ds_u) / self.s_u, 0.0)
        return dx, ds_l, ds_u, dz_l, dz_u

    def max_step(self, d: tuple[np.ndarray, ...]) -> float:
        """Largest ``α ≤ 1`` keeping ``s + α ds ≥ 0`` and ``z + α dz ≥ 0``."""
        alpha = 1.0
        for val, dval in zip((self.s_l, self.s_u, self.z_l, self.z_u), d[1:], strict=True):
            neg = dval < 0.0
            if np.any(neg):
                alpha = min(alpha, float(np.min(-val[neg] / dval[neg])))
        return alpha


def solve_dense_qp(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    lba: np.ndarray,
    uba: np.ndarray,
    lbx: np.ndarray,
    ubx: np.ndarray,
    *,
    max_iter: int = MAX_ITER,
    tol: float = TOL,
    tol_mu: float = TOL_MU,
) -> DenseQpResult:
    """Solve the dense QP (see the module); arrays as NumPy, ``A`` of shape ``(m, n)``."""
    H = np.asarray(H, float)
    g = np.asarray(g, float).ravel()
    A = np.asarray(A, float).reshape(-1, g.size)
    n, m = g.size, A.shape[0]
    lo = np.concatenate([np.asarray(lba, float).ravel(), np.asarray(lbx, float).ravel()])
    hi = np.concatenate([np.asarray(uba, float).ravel(), np.asarray(ubx, float).ravel()])
    has_lo = lo > -INF
    has_hi = hi < INF
    nc = int(has_lo.sum() + has_hi.sum())
    lo_f = np.where(has_lo, lo, 0.0)
    hi_f = np.where(has_hi, hi, 0.0)
    # tolerances relative to the data, the dual and complementarity ones to |g| alone
    # (see TOL)
    g_scale = max(float(np.max(np.abs(g), initial=0.0)), tol)
    tol_d = tol * g_scale
    tol_c = tol_mu * g_scale
    tol_p = tol * (1.0 + float(max(np.max(np.abs(lo_f)), np.max(np.abs(hi_f)))))

    def C(x: np.ndarray) -> np.ndarray:
        return np.concatenate([A @ x, x])

    def Ct(y: np.ndarray) -> np.ndarray:
        return A.T @ y[:m] + y[m:]

    x = np.zeros(n)
    v = C(x)
    s_l = np.where(has_lo, np.maximum(v - lo_f, 1.0), 1.0)
    s_u = np.where(has_hi, np.maximum(hi_f - v, 1.0), 1.0)
    z_l = np.where(has_lo, 1.0, 0.0)
    z_u = np.where(has_hi, 1.0, 0.0)
    converged = False
    it = 0
    for it in range(max_iter + 1):
        v = C(x)
        Hx = H @ x
        Clam = Ct(z_l - z_u)
        rd = Hx + g - Clam
        rp_l = np.where(has_lo, v - lo_f - s_l, 0.0)
        rp_u = np.where(has_hi, hi_f - v - s_u, 0.0)
        mu = float(s_l @ z_l + s_u @ z_u) / nc if nc else 0.0
        err_d = float(np.max(np.abs(rd), initial=0.0))
        err_p = max(
            float(np.max(np.abs(rp_l), initial=0.0)), float(np.max(np.abs(rp_u), initial=0.0))
        )
        # the dual residual relative to its rounding floor too: the size of the terms it
        # sums, per entry |H||x| + |C|ᵀ|z_l − z_u| + |g| (its computed value is exact
        # only to about n·eps of that; max |Hx| alone is smaller where the terms cancel,
        # and on a step with a tiny gradient left the tolerance below rounding, so the
        # iterates wandered in a flat direction until the cap)
        lam_abs = np.abs(z_l - z_u)
        size_d = float(
            np.max(
                np.abs(H) @ np.abs(x) + np.abs(A).T @ lam_abs[:m] + lam_abs[m:] + np.abs(g),
                initial=0.0,
            )
        )
        if err_d <= max(tol_d, tol * size_d) and err_p <= tol_p and mu <= tol_c:
            converged = True
            break
        if it == max_iter:
            break
        W = z_l / s_l + z_u / s_u
        # einsum, not a matrix product: BLAS's threaded GEMM on this small product stalled
        # for milliseconds on a loaded 2-core machine (threads waiting for each other)
        K = H + np.einsum("ki,kj->ij", W[:m, None] * A, A) + np.diag(W[m:])
        Lc = np.linalg.cholesky(K)

        it_state = _Iterate(A, Lc, rd, rp_l, rp_u, s_l, s_u, z_l, z_u, has_lo, has_hi)
        direction = it_state.direction
        max_step = it_state.max_step

        aff = direction(s_l * z_l, s_u * z_u)
        a_aff = max_step(aff)
        mu_aff = (
            float(
                (s_l + a_aff * aff[1]) @ (z_l + a_aff * aff[3])
                + (s_u + a_aff * aff[2]) @ (z_u + a_aff * aff[4])
            )
            / nc
            if nc
            else 0.0
        )
        sigma = (mu_aff / mu) ** 3 if mu > 0.0 else 0.0
        cor = direction(
            np.where(has_lo, s_l * z_l + aff[1] * aff[3] - sigma * mu, 0.0),
            np.where(has_hi, s_u * z_u + aff[2] * aff[4] - sigma * mu, 0.0),
        )
        alpha = min(1.0, TAU * max_step(cor))
        x = x + alpha * cor[0]
        s_l = s_l + alpha * cor[1]
        s_u = s_u + alpha * cor[2]
        z_l = z_l + alpha * cor[3]
        z_u = z_u + alpha * cor[4]
    lam = z_u - z_l
    return DenseQpResult(x, lam[:m], lam[m:], it, converged)
